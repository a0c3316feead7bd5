"""Inference for Gaussian HMMs and explicit-duration HSMMs: pure functions, NamedTuple results.

Every function takes a params object (:class:`HMMParams` or :class:`HSMMParams`) and the
log-emissions (T, K) (see :func:`log_emission`); several sequences are passed concatenated
with ``lengths``. An HSMM segment never crosses a sequence boundary, and by default the
final segment of a sequence is right-censored: it may still be running at the last frame
and contributes ``S_k(d) = sum_{d' >= d} p_k(d')`` instead of ``p_k(d)``. With that
convention an HSMM with geometric durations equals the HMM with the same self-transitions,
and it is the only one the filters use (online, the current segment has not ended).
``censor_final_segment=False`` (score, posteriors, Viterbi) instead takes each sequence to
end with a complete segment, which suits whole demonstrations.

The time recursions are compiled (``_kernels``); ``filter_step`` runs one compiled step
with constant work per step: O(K * max_duration + K^2) for an HSMM, O(K^2) for an HMM.

Exact far from the data: the scaled kernels' results are accepted only where a bound
proves them exact to ``exactness.EXACT_RTOL`` relative, and the other sequences are
recomputed by kernels that cannot lose a path (:mod:`~hsmm_study.models.exactness`). The
online filter (:func:`filter_step`) does not know the future, so it always runs in log
space (its state carries log probabilities).
"""

import math
from typing import NamedTuple

import numpy as np

from hsmm_study.models import _kernels, exactness
from hsmm_study.models.durations import duration_support, log_survival
from hsmm_study.models.exactness import (
    log_likelihood_per_sequence,
    params_duration_constants,
    read_only,
    safe_log,
)
from hsmm_study.models.gaussian import cholesky, log_density
from hsmm_study.models.params import HSMMParams, check_params


class FilterResult(NamedTuple):
    """``state_probs[t] = p(s_t | o_1..t)`` (T, K); ``log_likelihood[t] = log p(o_1..t)`` (T,)."""

    state_probs: np.ndarray
    log_likelihood: np.ndarray


class FilterState(NamedTuple):
    """The online filter's state: the log of the normalised forward variable plus the
    model constants it needs (all in log space, so no path is lost however far the
    observations are from the model).

    ``log_probs`` is (K,) for an HMM and (K, max_duration) over (state, elapsed duration)
    for an HSMM (``-inf`` for impossible cells; :attr:`probs` is its exponential);
    ``log_hazard``/``log_continuation`` are the HSMM's per-(state, elapsed) log end and
    continue probabilities, ``duration_support`` the (lo, hi) durations of each state
    (empty for an HMM); ``log_initial``/``log_transition`` the logs of the initial and
    transition probabilities.
    """

    log_probs: np.ndarray
    log_likelihood: float
    n_steps: int
    log_hazard: np.ndarray
    log_continuation: np.ndarray
    duration_support: tuple
    log_initial: np.ndarray
    log_transition: np.ndarray

    @property
    def probs(self) -> np.ndarray:
        """The normalised forward variable, ``exp(log_probs)``."""
        return np.exp(self.log_probs)


class ForwardResult(NamedTuple):
    """Filtered probs (T, K), per-step log normalisers (T,), log-likelihood per sequence."""

    state_probs: np.ndarray
    log_normalisers: np.ndarray
    log_likelihood: np.ndarray


class HMMPosteriors(NamedTuple):
    """Smoothed ``p(s_t | o)`` (T, K), expected transition and initial counts, log-likelihoods."""

    state_probs: np.ndarray
    transition_counts: np.ndarray
    initial_counts: np.ndarray
    log_likelihood: np.ndarray


class HSMMPosteriors(NamedTuple):
    """Smoothed HSMM posteriors.

    ``state_probs`` (T, K); ``start_probs[t, k]`` the posterior that a segment of k starts at
    t (T, K); ``duration_counts[k, d-1]`` the expected number of non-final segments of k
    with duration d; ``censored_counts[k, d-1]`` the expected number of final segments of
    k observed for d steps (right-censored, or complete with ``censor_final_segment=False``);
    expected transition and initial counts; the log-likelihood per sequence.
    """

    state_probs: np.ndarray
    start_probs: np.ndarray
    duration_counts: np.ndarray
    censored_counts: np.ndarray
    transition_counts: np.ndarray
    initial_counts: np.ndarray
    log_likelihood: np.ndarray


class ViterbiResult(NamedTuple):
    """Most probable state path (T,) and its joint log-probability per sequence."""

    states: np.ndarray
    log_prob: np.ndarray


class Sample(NamedTuple):
    """Sampled observations (n_steps, D) and hidden states (n_steps,)."""

    X: np.ndarray
    states: np.ndarray


def _is_hsmm(params) -> bool:
    check_params(params)
    return isinstance(params, HSMMParams)


def sequence_bounds(lengths, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """``(starts, ends)`` of each sequence; ``lengths=None`` means one sequence."""
    if lengths is None:
        lengths = np.array([n_samples])
    lengths = np.asarray(lengths)
    if lengths.ndim != 1 or lengths.size == 0 or not np.issubdtype(lengths.dtype, np.integer):
        raise ValueError(f"lengths must be a non-empty 1-d integer array, found {lengths!r}")
    if np.any(lengths < 1):
        raise ValueError(f"lengths must be positive, found {lengths.tolist()}")
    if lengths.sum() != n_samples:
        raise ValueError(f"lengths sum to {int(lengths.sum())}, but there are {n_samples} samples")
    ends = np.cumsum(lengths).astype(np.int64)
    return ends - lengths.astype(np.int64), ends


def _check_log_emission(params, log_emission) -> np.ndarray:
    log_b = np.ascontiguousarray(log_emission, dtype=float)
    if log_b.ndim != 2 or log_b.shape[1] != params.n_states or log_b.shape[0] < 1:
        raise ValueError(
            f"log_emission must have shape (T, {params.n_states}), found {log_b.shape}"
        )
    if np.any(np.isnan(log_b)) or np.any(log_b == np.inf):
        raise ValueError("log_emission contains NaN or +inf")
    impossible = np.flatnonzero(np.all(log_b == -np.inf, axis=1))
    if impossible.size:
        raise ValueError(f"log_emission row {impossible[0]} is -inf for every state")
    return log_b


def log_emission(params, X: np.ndarray) -> np.ndarray:
    """Log-densities (T, K) of observations ``X`` (T, D) under each state's Gaussian."""
    check_params(params)
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != params.n_dims:
        raise ValueError(f"X must have shape (T, {params.n_dims}), found {X.shape}")
    return log_density(X, params.means, params.covariances)


def _check_censoring(params, censor_final_segment) -> bool:
    """``_is_hsmm(params)``; a complete final segment (``False``) needs an HSMM."""
    hsmm = _is_hsmm(params)
    if not isinstance(censor_final_segment, bool | np.bool_):
        raise ValueError(
            f"censor_final_segment must be True or False, found {censor_final_segment!r}"
        )
    if not censor_final_segment and not hsmm:
        raise ValueError("censor_final_segment=False needs HSMMParams (explicit durations), "
                         f"found {type(params).__name__}")
    return hsmm


def forward(params, log_emission, lengths=None, censor_final_segment=True) -> ForwardResult:
    """Forward pass (compiled; exact, see the module docstring) for either model kind.

    ``state_probs`` and ``log_normalisers`` are the filter's (the segment at t may still
    run); ``censor_final_segment=False`` (HSMM) makes ``log_likelihood`` that of sequences
    whose last segment ends at their last frame.
    """
    log_b = _check_log_emission(params, log_emission)
    hsmm = _check_censoring(params, censor_final_segment)
    starts, ends = sequence_bounds(lengths, log_b.shape[0])
    A = np.ascontiguousarray(params.transition_matrix)
    if hsmm:
        fwd = exactness.hsmm_forward(log_b, starts, ends, params.initial_probs, A,
                                     params_duration_constants(params),
                                     censor_final_segment)
        probs, log_c, log_z = fwd.probs, fwd.log_c, fwd.log_z
    else:
        probs, log_c, _, _ = exactness.hmm_forward(log_b, starts, ends, params.initial_probs, A,
                                                   forward_only=True)
        log_z = 0.0
    return ForwardResult(probs, log_c, log_likelihood_per_sequence(log_c, starts) + log_z)


def filter_states(params, log_emission) -> FilterResult:
    """The filtering distribution ``p(s_t | o_1..t)`` and ``log p(o_1..t)`` of one sequence."""
    fwd = forward(params, log_emission)
    return FilterResult(fwd.state_probs, np.cumsum(fwd.log_normalisers))


def score(params, log_emission, lengths=None, censor_final_segment=True) -> float:
    """Total log-likelihood of all sequences (see :func:`forward` for the final segment)."""
    return float(forward(params, log_emission, lengths, censor_final_segment)
                 .log_likelihood.sum())


def hmm_posteriors_arrays(log_b, starts, ends, initial_probs, transition_matrix) -> HMMPosteriors:
    """HMM forward-backward on raw arrays (no validation): the EM inner loop."""
    gamma, trans, _, log_c = exactness.hmm_forward_backward(log_b, starts, ends, initial_probs,
                                                            transition_matrix)
    return HMMPosteriors(
        gamma, trans, gamma[starts].sum(axis=0), log_likelihood_per_sequence(log_c, starts)
    )


def hsmm_posteriors_arrays(
    log_b, starts, ends, initial_probs, transition_matrix, duration_logpmf,
    censor_final_segment=True, with_start_probs=True,
) -> HSMMPosteriors:
    """HSMM forward-backward on raw arrays (no validation): the EM inner loop.

    With ``censor_final_segment=False`` every sequence ends with a complete segment and
    ``censored_counts`` holds the expected durations of those final segments.
    ``with_start_probs=False`` (EM) leaves ``start_probs`` ``None`` (``initial_counts``
    is the same).
    """
    log_likelihood, out = exactness.hsmm_forward_backward(
        log_b, starts, ends, initial_probs, transition_matrix, duration_logpmf,
        censor_final_segment, with_start_probs,
    )
    return HSMMPosteriors(
        state_probs=out.gamma,
        start_probs=out.start_probs,
        duration_counts=out.duration_counts,
        censored_counts=out.censored_counts,
        transition_counts=out.transition_counts,
        initial_counts=out.first_starts.sum(axis=0),
        log_likelihood=log_likelihood,
    )


def backward(params, log_emission, lengths=None) -> np.ndarray:
    """Scaled backward messages (T, K), divided by the forward normalisers after t.

    HMM: ``beta[t, k] ∝ p(o_{t+1..} | s_t = k)`` (1 at each sequence's last frame), so
    ``forward(...).state_probs * beta`` are the posteriors. HSMM: the segment-start message
    ``∝ p(o_{t..} | a segment of k starts at t)`` (censored final segment). Exact; a
    message of a state the forward pass finds (nearly) impossible can exceed the double
    range and is then ``inf``.
    """
    log_b = _check_log_emission(params, log_emission)
    starts, ends = sequence_bounds(lengths, log_b.shape[0])
    pi, A = params.initial_probs, params.transition_matrix
    if _is_hsmm(params):
        return exactness.hsmm_forward_backward(log_b, starts, ends, pi, A,
                                               params.duration_logpmf)[1].bstart
    return exactness.hmm_forward_backward(log_b, starts, ends, pi, A)[2]


def posteriors(params, log_emission, lengths=None, censor_final_segment=True):
    """Forward-backward: :class:`HMMPosteriors` or :class:`HSMMPosteriors` (HSMM: the final
    segment right-censored, or complete with ``censor_final_segment=False``)."""
    log_b = _check_log_emission(params, log_emission)
    hsmm = _check_censoring(params, censor_final_segment)
    starts, ends = sequence_bounds(lengths, log_b.shape[0])
    if hsmm:
        return hsmm_posteriors_arrays(
            log_b, starts, ends, params.initial_probs, params.transition_matrix,
            params.duration_logpmf, censor_final_segment,
        )
    return hmm_posteriors_arrays(
        log_b, starts, ends, params.initial_probs, params.transition_matrix
    )


def viterbi(params, log_emission, lengths=None, censor_final_segment=True) -> ViterbiResult:
    """Most probable state path (HMM) or segmentation (HSMM; final segment censored, or
    complete with ``censor_final_segment=False``)."""
    log_b = _check_log_emission(params, log_emission)
    hsmm = _check_censoring(params, censor_final_segment)
    starts, ends = sequence_bounds(lengths, log_b.shape[0])
    log_pi = safe_log(params.initial_probs)
    log_A = safe_log(params.transition_matrix)
    if hsmm:
        logpmf = params.duration_logpmf
        final = log_survival(logpmf) if censor_final_segment else logpmf
        path, best = _kernels.hsmm_viterbi(
            log_b, starts, ends, log_pi, log_A, read_only(logpmf), read_only(final),
            duration_support(logpmf)[1],
        )
    else:
        path, best = _kernels.hmm_viterbi(log_b, starts, ends, log_pi, log_A)
    return ViterbiResult(path, best)


def segments(states, lengths=None) -> np.ndarray:
    """Runs of equal states per sequence: int array (n_segments, 4) of
    ``(sequence, state, start, duration)``, ``start`` counted within the sequence."""
    states = np.asarray(states)
    if states.ndim != 1:
        raise ValueError(f"states must be 1-d, found shape {states.shape}")
    starts, ends = sequence_bounds(lengths, states.shape[0])
    rows = []
    for i, (t0, t1) in enumerate(zip(starts, ends, strict=True)):
        path = states[t0:t1]
        change = np.flatnonzero(np.diff(path)) + 1
        first = np.concatenate([[0], change])
        last = np.concatenate([change, [path.size]])
        rows.append(np.column_stack([np.full(first.size, i), path[first], first, last - first]))
    return np.vstack(rows).astype(np.int64)


def filter_init(params) -> FilterState:
    """The filter before any observation."""
    hsmm = _is_hsmm(params)
    k = params.n_states
    log_pi, log_A = safe_log(params.initial_probs), safe_log(params.transition_matrix)
    if hsmm:
        dc = params_duration_constants(params)
        return FilterState(np.full((k, params.max_duration), -np.inf), 0.0, 0,
                           dc.log_hazard, dc.log_continuation, (dc.lo, dc.hi), log_pi, log_A)
    empty = np.zeros((0, 0))
    return FilterState(np.full(k, -np.inf), 0.0, 0, empty, empty, (), log_pi, log_A)


def filter_step(
    params, state: FilterState, log_emission_row, check: bool = True
) -> tuple[FilterState, np.ndarray, float]:
    """One exact (log-space) filter step: ``(new_state, p(s_t | o_1..t) (K,),
    log p(o_t | o_1..t-1))``. ``check=False`` skips validating ``params`` and the row
    (for a caller that computed a float (K,) row of log-densities itself)."""
    if check:
        hsmm = _is_hsmm(params)
        log_b = np.asarray(log_emission_row, dtype=float)
        if log_b.shape != (params.n_states,):
            raise ValueError(
                f"log_emission_row must have shape ({params.n_states},), found {log_b.shape}"
            )
        values = log_b.tolist()
        # the sum is NaN or +inf for NaN, +inf (or a sum that overflows: then check each)
        if not sum(values) < math.inf and not all(v < math.inf for v in values):
            raise ValueError("log_emission_row contains NaN or +inf")
    else:
        hsmm = isinstance(params, HSMMParams)
        log_b = log_emission_row
    first = state.n_steps == 0
    if hsmm:
        lo, hi = state.duration_support
        log_probs, state_probs, log_c = _kernels.hsmm_filter_step_log(
            state.log_probs, first, log_b, state.log_initial, state.log_transition,
            state.log_hazard, state.log_continuation, lo, hi,
        )
    else:
        log_probs, state_probs, log_c = _kernels.hmm_filter_step_log(
            state.log_probs, first, log_b, state.log_initial, state.log_transition
        )
    # the constructor, not _replace (a third of the step's Python time)
    new_state = FilterState(log_probs, state.log_likelihood + log_c, state.n_steps + 1,
                            *state[3:])
    return new_state, state_probs, log_c


def sample(params, n_steps: int, random_state=None) -> Sample:
    """Draw ``n_steps`` observations; an HSMM's last segment is cut at ``n_steps``."""
    check_params(params)
    if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, found {n_steps!r}")
    rng = np.random.default_rng(random_state)
    k = params.n_states
    states = np.empty(n_steps, dtype=np.int64)
    current = rng.choice(k, p=params.initial_probs)
    if _is_hsmm(params):
        pmf = np.exp(params.duration_logpmf)
        pmf = pmf / pmf.sum(axis=1, keepdims=True)
        t = 0
        while t < n_steps:
            d = 1 + rng.choice(params.max_duration, p=pmf[current])
            states[t : t + d] = current
            t += d
            current = rng.choice(k, p=params.transition_matrix[current])
    else:
        for t in range(n_steps):
            states[t] = current
            current = rng.choice(k, p=params.transition_matrix[current])
    chol = cholesky(params.covariances)
    z = rng.standard_normal((n_steps, params.n_dims))
    X = params.means[states] + np.einsum("tij,tj->ti", chol[states], z)
    return Sample(X, states)
