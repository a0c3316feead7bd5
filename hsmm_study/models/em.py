"""The EM machinery shared by :class:`GaussianHMM` and :class:`GaussianHSMM`.

The base class validates hyperparameters and data in ``fit``, initialises by k-bins, runs
the E/M loop with one BLAS thread and one Cholesky per state per iteration, and keeps a
:class:`ConvergenceMonitor`. Subclasses provide the E-step and the transition/duration
M-step; the emission M-step (with ``reg``) lives here, once.
"""

import contextlib
import logging
import numbers
import sys
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numba import njit
from threadpoolctl import ThreadpoolController

from hsmm_study.models import REG_SCALES, REG_SCHEDULES, _kernels, inference
from hsmm_study.models.estimator import EstimatorMixin
from hsmm_study.models.exactness import read_only
from hsmm_study.models.gaussian import cholesky

logger = logging.getLogger(__name__)
_DECREASE_WARNED = False


def _mark_decrease_warned() -> None:
    global _DECREASE_WARNED
    _DECREASE_WARNED = True

#: an objective drop larger than this (relative, plus the same absolute) is reported
DECREASE_RTOL = 1e-10
#: mass of the initial transition/initial distributions put off the left-to-right path
#: when training is not strictly left-to-right (so EM can still move it)
OFF_PATH_MASS = 1e-2
#: states with less posterior mass than this keep their previous emission parameters
MIN_STATE_MASS = 1e-8


_SINGLE_THREAD_DEPTH = 0  # open single_thread() blocks in this thread
_CONTROLLER: list = [None, -1]  # the ThreadpoolController and len(sys.modules) when made


def threadpool_limits(limits: int):
    """``threadpoolctl.threadpool_limits(limits)`` with the thread pools found once: finding
    them (scanning the loaded libraries) costs about 1 ms, so a controller is kept and made
    again only after an import (a new module may have loaded a new pool)."""
    if _CONTROLLER[1] != len(sys.modules):
        _CONTROLLER[:] = [ThreadpoolController(), len(sys.modules)]
    return _CONTROLLER[0].limit(limits=limits)


@contextlib.contextmanager
def single_thread():
    """One BLAS thread inside the block (small matrix calls are faster so). Fits inside an
    outer block (an experiment's repeats) do not set the limit again, which costs ms."""
    global _SINGLE_THREAD_DEPTH
    if _SINGLE_THREAD_DEPTH:
        yield
        return
    with threadpool_limits(limits=1):
        _SINGLE_THREAD_DEPTH += 1
        try:
            yield
        finally:
            _SINGLE_THREAD_DEPTH -= 1


@dataclass(frozen=True)
class ConvergenceMonitor:
    """EM's objective after each E-step, iterations run, and whether ``tol`` was met.

    ``history[i]``: the objective EM ascends (log-likelihood + log-prior of the covariances
    with ``reg_schedule="constant"``, the log-likelihood alone with ``"init_then_squared"``,
    docs/models.md) of the parameters of iteration i; ``log_likelihood[i]`` the
    log-likelihood alone. ``growth_iterations``: the entries of ``history`` that are the
    first of a larger ``max_duration`` (HSMM; a different model, so the step into them is
    not an EM step and may lose objective); ``max_durations``: the max_duration of each
    phase (empty for the HMM)."""

    history: tuple[float, ...]
    n_iter: int
    converged: bool
    log_likelihood: tuple[float, ...] = ()
    growth_iterations: tuple[int, ...] = ()
    max_durations: tuple[int, ...] = ()




def regularised_covariances(covariances: np.ndarray, reg) -> np.ndarray:
    """Symmetrised covariances with ``reg`` (a number, one value per dimension (D,), or one
    row per state (K, D)) added to every diagonal (the only place it is)."""
    covariances = read_only(covariances)  # read-only views: one compiled signature
    diagonal = np.broadcast_to(np.asarray(reg, dtype=float), covariances.shape[:-1])
    return _symmetrised_plus_diagonal(covariances, read_only(diagonal))


@njit(cache=True)
def _symmetrised_plus_diagonal(covariances, diagonal):
    """``(C + C^T) / 2`` of each (D, D) matrix plus ``diagonal[k]`` on its diagonal."""
    K, D, _ = covariances.shape
    out = np.empty((K, D, D))
    for k in range(K):
        for i in range(D):
            for j in range(D):
                out[k, i, j] = 0.5 * (covariances[k, i, j] + covariances[k, j, i])
            out[k, i, i] += diagonal[k, i]
    return out


def covariance_prior(reg_diag: np.ndarray, n_frames: int, n_states: int) -> np.ndarray:
    """The diagonal ``psi`` (D,) of the fixed prior scale matrix of every state's
    covariance (``reg_schedule="constant"``): ``reg_diag`` (what :func:`reg_diagonal` gives)
    times the mean number of frames per state, ``n_frames / n_states``. The MAP M-step is
    then ``(S_k + diag(psi)) / N_k`` (scatter ``S_k``, mass ``N_k``): ``reg_diag`` added
    to a state that holds the average mass, less to a heavier one, more to a lighter one."""
    return np.asarray(reg_diag, dtype=float) * (float(n_frames) / n_states)


def covariance_log_prior(chol: np.ndarray, psi: np.ndarray) -> float:
    """``-1/2 sum_k tr(diag(psi) Sigma_k^-1)`` from the Cholesky factors (K, D, D) of the
    covariances: the log of the (improper) inverse-Wishart prior ``IW(diag(psi), nu=-(D+1))``
    of each state, without its normaliser (docs/models.md, "EM objective"). By forward
    substitution, ``L_k^-1 diag(sqrt(psi))`` column by column (:func:`_prior_trace`), no
    inverse of a covariance."""
    chol = np.ascontiguousarray(chol, dtype=float)
    root = np.ascontiguousarray(np.sqrt(np.asarray(psi, dtype=float)))
    if chol.ndim != 3 or chol.shape[1:] != (root.size, root.size):
        raise ValueError(f"chol must have shape (K, {root.size}, {root.size}), found "
                         f"{chol.shape}")
    return -0.5 * _prior_trace(chol, root)


@njit(cache=True)
def _prior_trace(chol, root):
    """``sum_k ||L_k^-1 diag(root)||_F^2``: column d of ``L_k^-1 diag(root)`` is zero above
    d, ``root[d] / L_dd`` at d and below it by forward substitution."""
    K, D, _ = chol.shape
    y = np.empty(D)
    total = 0.0
    for k in range(K):
        for d in range(D):
            v = root[d] / chol[k, d, d]
            y[d] = v
            acc = v * v
            for i in range(d + 1, D):
                s = 0.0
                for j in range(d, i):
                    s += chol[k, i, j] * y[j]
                v = -s / chol[k, i, i]
                y[i] = v
                acc += v * v
            total += acc
    return total


def reg_diagonal(X: np.ndarray, reg: float, reg_scale) -> np.ndarray:
    """What ``reg`` adds to each covariance diagonal (D,) for training data ``X`` (T, D).

    ``"data"``: ``reg`` times each dimension's variance in ``X``, so the regularisation (and
    every fit) is the same whatever the units of each feature (metres or millimetres, per
    frame or per second). A dimension that is constant in ``X`` has no scale of its own; it
    gets ``reg`` in absolute units (logged). An array (D,): ``reg`` times these variances
    (e.g. of a whole training set, so that the models of several classes are regularised
    alike). ``"absolute"``: ``reg`` in the data's units.
    """
    if isinstance(reg_scale, str):
        if reg_scale == "absolute":
            return np.full(X.shape[1], float(reg))
        variance = X.var(axis=0)
    else:
        variance = np.asarray(reg_scale, dtype=float)
        if variance.shape != (X.shape[1],):
            raise ValueError(f"reg_scale must hold one variance per dimension ({X.shape[1]}), "
                             f"found shape {variance.shape}")
    constant = ~(variance > 0.0)
    if np.any(constant):
        logger.warning("dims %s have zero variance in the training data; reg_scale adds "
                       "reg=%g in absolute units there", np.flatnonzero(constant).tolist(), reg)
    return float(reg) * np.where(constant, 1.0, variance)


def centred_outer(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(centre, XcT)``: the data part of the emission M-step, computed once per fit: the
    data mean (D,) and the centred data transposed, ``(X - centre).T`` (D, T) C-contiguous,
    from which :func:`_moment_sums` forms every state's mass, first and second moments."""
    centre = X.mean(axis=0)
    XcT = np.empty((X.shape[1], X.shape[0]))
    np.subtract(X.T, centre[:, None], out=XcT)
    return centre, XcT


#: time steps per block of :func:`_moment_sums` (its scratch rows stay in L1)
_MOMENT_BLOCK = 512
# reassociation vectorises the sums; the flags of the kernels (one set of numba functions)
@njit(cache=True, fastmath=_kernels.REASSOC_FLAGS, error_model="numpy")
def _moment_sums(XcT, W):
    """Per state k the sums over time of ``w_tk``, ``w_tk x_ti`` and ``w_tk x_ti x_tj``
    (``i <= j`` in ``np.triu_indices`` order): (K, 1 + D + D(D+1)/2), from the centred data
    ``XcT`` (D, T) and the posteriors ``W`` (T, K). Blocks of ``_MOMENT_BLOCK`` steps and
    four states at a time: each pass over a block's ``x_j`` feeds four sums (the data stay
    in L1; no (D(D+1)/2, T) product rows are streamed from memory)."""
    D, T = XcT.shape
    K = W.shape[1]
    n_out = 1 + D + D * (D + 1) // 2
    groups = (K + 3) // 4
    out = _kernels._full(4 * groups, n_out, 0.0)
    WT = _kernels._full(4 * groups, _MOMENT_BLOCK, 0.0)  # the block's posteriors, a row a state
    Y = np.empty((4, _MOMENT_BLOCK))  # w_tk x_ti of four states
    y0, y1, y2, y3 = Y[0], Y[1], Y[2], Y[3]
    for t0 in range(0, T, _MOMENT_BLOCK):
        n = min(_MOMENT_BLOCK, T - t0)
        for u in range(n):
            for k in range(K):
                WT[k, u] = W[t0 + u, k]
        for g in range(groups):
            r = 4 * g
            w0, w1, w2, w3 = WT[r], WT[r + 1], WT[r + 2], WT[r + 3]
            s0 = s1 = s2 = s3 = 0.0
            for u in range(n):
                s0 += w0[u]
                s1 += w1[u]
                s2 += w2[u]
                s3 += w3[u]
            out[r, 0] += s0
            out[r + 1, 0] += s1
            out[r + 2, 0] += s2
            out[r + 3, 0] += s3
            at = 1 + D
            for i in range(D):
                xi = XcT[i, t0 : t0 + n]  # a slice: indices from 0 vectorise
                s0 = s1 = s2 = s3 = 0.0
                for u in range(n):
                    x = xi[u]
                    a0 = w0[u] * x
                    a1 = w1[u] * x
                    a2 = w2[u] * x
                    a3 = w3[u] * x
                    y0[u] = a0
                    y1[u] = a1
                    y2[u] = a2
                    y3[u] = a3
                    s0 += a0
                    s1 += a1
                    s2 += a2
                    s3 += a3
                out[r, 1 + i] += s0
                out[r + 1, 1 + i] += s1
                out[r + 2, 1 + i] += s2
                out[r + 3, 1 + i] += s3
                for j in range(i, D):
                    xj = XcT[j, t0 : t0 + n]
                    s0 = s1 = s2 = s3 = 0.0
                    for u in range(n):
                        x = xj[u]
                        s0 += y0[u] * x
                        s1 += y1[u] * x
                        s2 += y2[u] * x
                        s3 += y3[u] * x
                    out[r, at] += s0
                    out[r + 1, at] += s1
                    out[r + 2, at] += s2
                    out[r + 3, at] += s3
                    at += 1
    return out[:K]


@njit(cache=True)
def _gaussians_from_sums(sums, centre, min_mass):
    """Means (K, D), weighted covariances ``s2 / N - m m^T`` (K, D, D) with ``m = s1 / N``,
    and the masses with 1 for the states below ``min_mass`` (K,) from :func:`_moment_sums`'
    sums (the caller keeps the parameters of those states)."""
    K = sums.shape[0]
    D = centre.shape[0]
    means = np.empty((K, D))
    covariances = np.empty((K, D, D))
    safe = np.empty(K)
    m = np.empty(D)
    for k in range(K):
        mass = sums[k, 0]
        safe[k] = 1.0 if mass < min_mass else mass
        for i in range(D):
            m[i] = sums[k, 1 + i] / safe[k]
            means[k, i] = m[i] + centre[i]
        at = 1 + D
        for i in range(D):
            for j in range(i, D):
                c = sums[k, at] / safe[k] - m[i] * m[j]
                covariances[k, i, j] = c
                covariances[k, j, i] = c
                at += 1
    return means, covariances, safe


def weighted_gaussians(X, weights, reg, previous_means=None, previous_covariances=None,
                       moments=None, prior=None):
    """Emission M-step: per-state weighted means and covariances (+ ``reg``).

    ``prior`` (D,), the diagonal ``psi`` of :func:`covariance_prior`: the MAP covariance
    ``(S_k + diag(psi)) / N_k`` (``reg`` is then ignored); ``None``: the weighted covariance
    plus ``reg`` (the reference's schedule). Masses and moments about the data mean, all
    states in one compiled pass (:func:`_moment_sums`); ``moments`` (from
    :func:`centred_outer`) reuses the centred data across iterations. A state whose total
    weight is below ``MIN_STATE_MASS`` keeps its previous parameters.
    """
    centre, XcT = centred_outer(X) if moments is None else moments
    sums = _moment_sums(XcT, np.ascontiguousarray(weights, dtype=float))
    means, scatter, safe = _gaussians_from_sums(sums, centre, MIN_STATE_MASS)
    empty = sums[:, 0] < MIN_STATE_MASS
    any_empty = bool(empty.any())
    if any_empty and previous_means is None:
        raise ValueError(f"states {np.flatnonzero(empty).tolist()} have no data to initialise")
    if prior is not None:
        reg = np.asarray(prior, dtype=float)[None, :] / safe[:, None]
    covariances = regularised_covariances(scatter, reg)
    if any_empty:
        logger.warning("states %s received no data; keeping their previous emissions",
                       np.flatnonzero(empty).tolist())
        means[empty] = previous_means[empty]
        covariances[empty] = previous_covariances[empty]
    return means, covariances


def normalise_rows(counts: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Rows of ``counts`` normalised to sum to one; an all-zero row keeps ``previous``."""
    counts = np.asarray(counts, dtype=float)
    total = counts.sum(axis=-1, keepdims=True)
    ok = total[..., 0] > 1e-300
    if ok.all():
        return counts / total
    out = np.array(previous, dtype=float)
    out[ok] = counts[ok] / total[ok]
    return out


def k_bins(X: np.ndarray, starts: np.ndarray, ends: np.ndarray, n_states: int):
    """Split every sequence into ``n_states`` equal time bins: (state labels (T,), bin
    lengths (n_sequences, n_states))."""
    labels = np.empty(X.shape[0], dtype=np.int64)
    bin_lengths = np.empty((starts.size, n_states), dtype=np.int64)
    for i, (t0, t1) in enumerate(zip(starts, ends, strict=True)):
        edges = np.linspace(0, t1 - t0, n_states + 1).round().astype(int)
        bin_lengths[i] = np.diff(edges)
        labels[t0:t1] = np.repeat(np.arange(n_states), bin_lengths[i])
    return labels, bin_lengths


def _check_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, found {value!r}")
    return int(value)


def _check_real(value, name: str, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or np.isnan(value):
        raise ValueError(f"{name} must be a real number, found {value!r}")
    if positive and not (0 < value < np.inf):
        raise ValueError(f"{name} must be positive and finite, found {value!r}")
    return float(value)


class GaussianEMModel(EstimatorMixin, ABC):
    """Base class of the full-covariance Gaussian HMM and HSMM (EM over ``X, lengths``).

    scikit-learn's conventions: the ``__init__`` arguments are the hyperparameters
    (``get_params``/``set_params``, ``sklearn.base.clone``, a repr of the non-default
    ones), checked in ``fit``; fitted state ends in ``_``."""

    _params_class = None

    def __init__(self, n_states, n_iter=40, tol=1e-4, reg=1e-2, left_to_right=False,
                 random_state=None, reg_scale="data", reg_schedule="constant"):
        self.n_states = n_states
        self.n_iter = n_iter
        self.tol = tol
        self.reg = reg
        self.reg_scale = reg_scale
        self.reg_schedule = reg_schedule
        self.left_to_right = left_to_right
        self.random_state = random_state

    # -- validation -----------------------------------------------------------------
    def _validate_hyperparameters(self) -> None:
        _check_int(self.n_states, "n_states", 1)
        _check_int(self.n_iter, "n_iter", 1)
        _check_real(self.tol, "tol", positive=False)
        _check_real(self.reg, "reg", positive=True)
        if self.reg_schedule not in REG_SCHEDULES:
            raise ValueError(f"reg_schedule must be one of {list(REG_SCHEDULES)}, found "
                             f"{self.reg_schedule!r}")
        if isinstance(self.reg_scale, str):
            if self.reg_scale not in REG_SCALES:
                raise ValueError(f"reg_scale must be one of {list(REG_SCALES)} or an array of "
                                 f"per-dimension variances, found {self.reg_scale!r}")
        else:
            scale = np.asarray(self.reg_scale)
            if (scale.ndim != 1 or not np.issubdtype(scale.dtype, np.number)
                    or not np.all(np.isfinite(scale)) or np.any(scale < 0)):
                raise ValueError("reg_scale as an array must be 1-d, finite and non-negative "
                                 f"(one variance per dimension), found {self.reg_scale!r}")
        if not isinstance(self.left_to_right, (bool, np.bool_)):
            raise ValueError(f"left_to_right must be True or False, found {self.left_to_right!r}")

    def _validate_data(self, X, lengths, min_length: int):
        X = np.asarray(X)
        if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] == 0:
            raise ValueError(f"X must be a non-empty 2-d array (T, D), found shape {X.shape}")
        if not np.issubdtype(X.dtype, np.number) or np.issubdtype(X.dtype, np.complexfloating):
            raise ValueError(f"X must be real numbers, found dtype {X.dtype}")
        X = np.ascontiguousarray(X, dtype=float)
        if not np.all(np.isfinite(X)):
            rows = np.flatnonzero(~np.all(np.isfinite(X), axis=1))
            raise ValueError(f"X contains NaN or inf (first at row {rows[0]})")
        starts, ends = inference.sequence_bounds(lengths, X.shape[0])
        short = np.flatnonzero(ends - starts < min_length)
        if short.size:
            i = short[0]
            raise ValueError(
                f"demo {i} has {ends[i] - starts[i]} frames; n_states={self.n_states} needs "
                f"at least {min_length}"
            )
        return X, starts, ends

    def _check_fitted(self):
        if not hasattr(self, "params_"):
            raise ValueError(f"{type(self).__name__} is not fitted; call fit(X, lengths) first")

    # -- EM -------------------------------------------------------------------------
    def fit(self, X, lengths=None):
        """Estimate the parameters by EM from k-bins; returns ``self``.

        EM ascends the objective of docs/models.md ("EM objective"); ``monitor_.history``
        holds it after every E-step. An HSMM whose fitted durations reach its max_duration
        continues EM with a larger one (:meth:`_grown_max_duration`)."""
        self._validate_hyperparameters()
        X, starts, ends = self._validate_data(X, lengths, self.n_states)
        map_prior = self.reg_schedule == "constant"
        with single_thread():
            labels, bin_lengths = k_bins(X, starts, ends, self.n_states)
            weights = np.zeros((X.shape[0], self.n_states))
            weights[np.arange(X.shape[0]), labels] = 1.0
            moments = centred_outer(X)
            init_reg = reg_diagonal(X, self.reg, self.reg_scale)
            if map_prior:
                prior = covariance_prior(init_reg, X.shape[0], self.n_states)
                step_reg = init_reg
            else:  # the reference's protocol: reg at k-bins, reg**2 per M-step
                prior = None
                step_reg = init_reg * self.reg
            means, covariances = weighted_gaussians(X, weights, init_reg, moments=moments,
                                                    prior=prior)
            state = self._initial_state(bin_lengths, starts, ends)
            history: list[float] = []
            log_likelihoods: list[float] = []
            decreases: list[tuple[int, float]] = []
            growth: list[int] = []
            max_durations = [self._max_duration_of(state)]
            converged = False
            budget = self.n_iter
            iteration = 0
            while iteration < budget:
                chol = cholesky(covariances)
                # the parameters' types as a fitted model's (one compiled signature)
                log_b = _kernels.gaussian_log_density(X, read_only(means),
                                                      np.ascontiguousarray(chol))
                post = self._e_step(log_b, starts, ends, state)
                ll = float(post.log_likelihood.sum())
                if not np.isfinite(ll):
                    raise ValueError(
                        f"log-likelihood became {ll} at iteration {iteration}; increase reg"
                    )
                objective = ll + (covariance_log_prior(chol, prior) if map_prior else 0.0)
                if history and iteration not in growth:
                    gain = objective - history[-1]
                    if gain < -DECREASE_RTOL * (1.0 + abs(history[-1])):
                        decreases.append((iteration, -gain))
                    converged = gain < self.tol
                history.append(objective)
                log_likelihoods.append(ll)
                grow_to = None
                if converged or iteration == budget - 1:  # the end of a phase
                    grow_to = self._grown_max_duration(state, ends - starts, len(growth))
                    if grow_to is None and converged:
                        break  # (out of iterations: one more M-step, as EM always did)
                    if grow_to is not None:
                        growth.append(iteration + 1)
                        max_durations.append(grow_to)
                        budget = iteration + 1 + self.n_iter
                        converged = False
                means, covariances = weighted_gaussians(
                    X, post.state_probs, step_reg, means, covariances, moments=moments,
                    prior=prior,
                )
                state = self._m_step(post, state, starts.size, grow_to=grow_to)
                iteration += 1
        if decreases:
            self._log_decreases(decreases, len(history))
        self.params_ = self._params_class(
            means=means, covariances=covariances, **state
        )
        self.monitor_ = ConvergenceMonitor(
            tuple(history), len(history), converged, tuple(log_likelihoods), tuple(growth),
            tuple(d for d in max_durations if d is not None))
        self.reg_diagonal_ = step_reg
        self.covariance_prior_ = prior
        logger.info("%s fit: %d iterations, objective %.6g (log-likelihood %.6g), "
                    "converged=%s", type(self).__name__, len(history), history[-1],
                    log_likelihoods[-1], converged)
        return self

    def _log_decreases(self, decreases, n_iterations: int) -> None:
        worst = max(decreases, key=lambda item: item[1])
        # The first such fit of a process warns; later ones (hundreds in a repeated
        # experiment) are logged at INFO so the warning stays readable.
        level = logging.INFO if _DECREASE_WARNED else logging.WARNING
        _mark_decrease_warned()
        why = ("reg_schedule='init_then_squared' adds reg to the covariances after each "
               "M-step, which is not the M-step of any fixed objective"
               if self.reg_schedule == "init_then_squared" else
               "with the MAP M-step this is round-off or a bug; please report it")
        logger.log(
            level,
            "%s: EM objective decreased in %d of %d iterations (first at iteration %d; "
            "largest drop %.3g at iteration %d); %s%s",
            type(self).__name__, len(decreases), n_iterations, decreases[0][0], worst[1],
            worst[0], why,
            "" if level == logging.INFO else
            " (further fits of this process log such decreases at INFO level)",
        )

    def _max_duration_of(self, state: dict) -> int | None:
        """The max_duration of ``state`` (HSMM), ``None`` for the HMM."""
        return None

    def _grown_max_duration(self, state: dict, lengths: np.ndarray, rounds: int) -> int | None:
        """A larger max_duration to continue EM with once a phase has ended, or ``None``
        (the HMM has none)."""
        return None

    def _initial_state_structure(self) -> np.ndarray:
        """Non-zero pattern (K, K) of the initial transition matrix (EM keeps zeros)."""
        return self._initial_transitions(np.full(self.n_states, 2.0)) > 0

    @abstractmethod
    def _initial_transitions(self, mean_bin_lengths: np.ndarray) -> np.ndarray:
        """Initial transition matrix (K, K) from the mean k-bins lengths per state."""

    @abstractmethod
    def _initial_state(self, bin_lengths, starts, ends) -> dict:
        """Non-emission parameters after k-bins (keyword arguments of the params class)."""

    @abstractmethod
    def _e_step(self, log_b, starts, ends, state):
        """Posteriors (with ``state_probs`` and ``log_likelihood``) for log-emissions."""

    @abstractmethod
    def _m_step(self, post, state, n_sequences, grow_to=None) -> dict:
        """Re-estimated non-emission parameters from the posteriors (``grow_to``: the HSMM's
        new max_duration, ``None`` to keep it)."""

    def _initial_probs(self) -> np.ndarray:
        pi = np.zeros(self.n_states)
        pi[0] = 1.0
        if not self.left_to_right and self.n_states > 1:
            pi = (1.0 - OFF_PATH_MASS) * pi + OFF_PATH_MASS / self.n_states
        return pi

    def _m_step_start(self, post, state, n_sequences):
        pi = post.initial_counts / n_sequences
        A = normalise_rows(post.transition_counts, state["transition_matrix"])
        return pi / pi.sum(), A

    # -- using the fitted model -----------------------------------------------------
    def _log_emission(self, X, lengths):
        self._check_fitted()
        X, starts, ends = self._validate_data(X, lengths, 1)
        if X.shape[1] != self.params_.n_dims:
            raise ValueError(f"X has {X.shape[1]} dims; the model was fitted on "
                             f"{self.params_.n_dims}")
        return inference.log_emission(self.params_, X), ends - starts

    def _inference_kwargs(self) -> dict:
        """Keyword arguments the model passes to ``inference`` (the HSMM's censoring)."""
        return {}

    def score(self, X, lengths=None) -> float:
        """Total log-likelihood of the sequences in ``X`` (the convention of training)."""
        log_b, lengths = self._log_emission(X, lengths)
        return inference.score(self.params_, log_b, lengths, **self._inference_kwargs())

    def predict(self, X, lengths=None) -> np.ndarray:
        """Viterbi states (T,)."""
        log_b, lengths = self._log_emission(X, lengths)
        return inference.viterbi(self.params_, log_b, lengths,
                                 **self._inference_kwargs()).states

    def predict_proba(self, X, lengths=None) -> np.ndarray:
        """Smoothed state posteriors (T, K)."""
        log_b, lengths = self._log_emission(X, lengths)
        return inference.posteriors(self.params_, log_b, lengths,
                                    **self._inference_kwargs()).state_probs

    def sample(self, n_steps: int, random_state=None) -> inference.Sample:
        """Draw ``n_steps`` observations and states (``random_state`` defaults to the model's)."""
        self._check_fitted()
        seed = self.random_state if random_state is None else random_state
        return inference.sample(self.params_, n_steps, random_state=seed)

    def n_parameters(self) -> int:
        """Free parameters: ``K*D`` means, ``K*D*(D+1)/2`` covariances, ``m - 1`` for each
        row of the initial and transition distributions with ``m`` entries that training may
        change (:meth:`_transition_support`), plus the duration parameters (HSMM)."""
        self._check_fitted()
        k, d = self.params_.n_states, self.params_.n_dims
        initial, transitions = self._transition_support()
        free = k * d + k * d * (d + 1) // 2
        free += max(int(initial.sum()) - 1, 0)
        free += int(np.maximum(transitions.sum(axis=1) - 1, 0).sum())
        return free + self._n_duration_parameters()

    def _transition_support(self) -> tuple[np.ndarray, np.ndarray]:
        """Boolean masks (K,) and (K, K) of the initial/transition entries training can move."""
        initial = np.ones(self.n_states, dtype=bool)
        if self.left_to_right:
            initial[1:] = False
        transitions = np.asarray(self._initial_state_structure(), dtype=bool)
        return initial, transitions

    def _n_duration_parameters(self) -> int:
        return 0
