"""Follower prediction by Gaussian mixture regression (GMR) on the leader's forward filter.

The forward filter runs on the leader marginal of a joint HMM/HSMM, giving
``h_k(t) = p(s_t = k | o_1..t)``; each state's Gaussian conditional of the follower given
the leader is mixed with these weights:

    mean_t = sum_k h_k(t) m_k(t),   m_k(t) = mu_k^f + S_k^fl (S_k^ll)^-1 (o_t - mu_k^l)
    cov_t  = sum_k h_k(t) (S_k^cond + (m_k(t) - mean_t)(m_k(t) - mean_t)^T)

(the law of total covariance). :func:`predict_follower` does this for a whole sequence;
:class:`StreamingPredictor` does it one leader observation at a time in constant work.
"""

import math
from typing import NamedTuple

import numba
import numpy as np

from hsmm_study.models import _kernels, gaussian, inference
from hsmm_study.models.exactness import read_only
from hsmm_study.models.gaussian import check_dims
from hsmm_study.models.params import check_params

__all__ = [
    "FollowerPrediction", "StreamingPredictor", "StreamingState", "check_dims", "check_leader",
    "check_params", "mix_conditionals", "predict_follower",
]


class FollowerPrediction(NamedTuple):
    """GMR prediction of the follower for every step of a leader sequence."""

    mean: np.ndarray  # (T, d_f)
    covariance: np.ndarray  # (T, d_f, d_f)
    state_probs: np.ndarray  # (T, K), p(s_t | leader_1..t)


class StreamingState(NamedTuple):
    """Explicit state of a :class:`StreamingPredictor` after ``n_steps`` observations."""

    filter_state: object  # the models layer's ``inference.FilterState``
    state_probs: np.ndarray  # (K,), p(s_t | leader_1..t); the initial probs before any step
    log_likelihood: float  # log p(leader_1..t); 0.0 before any step
    n_steps: int


def check_leader(leader, n_leader_dims: int) -> np.ndarray:
    """The leader sequence as a float (T, d_l) array; ``ValueError`` on bad shape or NaN rows."""
    arr = np.asarray(leader, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"leader must be 2-D (T, {n_leader_dims}), found shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError("leader has 0 rows; expected at least one observation")
    if arr.shape[1] != n_leader_dims:
        raise ValueError(
            f"leader has {arr.shape[1]} columns; leader_dims has {n_leader_dims} entries"
        )
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        raise ValueError(
            f"leader row {bad[0]} contains NaN or inf ({bad.size} such rows); "
            "expected finite observations"
        )
    return arr


def _split_dims(params, leader_dims, follower_dims) -> tuple[np.ndarray, np.ndarray]:
    check_params(params)
    leader = check_dims(leader_dims, params.n_dims, "leader_dims")
    follower = check_dims(follower_dims, params.n_dims, "follower_dims")
    common = np.intersect1d(leader, follower)
    if common.size:
        raise ValueError(
            f"leader_dims {leader.tolist()} and follower_dims {follower.tolist()} overlap "
            f"in {common.tolist()}; expected disjoint sets"
        )
    return leader, follower


def mix_conditionals(
    state_probs: np.ndarray,
    leader: np.ndarray,
    conditionals: gaussian.ConditionalGaussians,
) -> tuple[np.ndarray, np.ndarray]:
    """Mixture mean (T, d_f) and total covariance (T, d_f, d_f) of per-state conditionals.

    ``state_probs`` (T, K) are the mixing weights and ``leader`` (T, d_l) the observations
    the conditionals are evaluated at.
    """
    state_means = conditionals.mean(leader)  # (T, K, d_f)
    mean = np.einsum("tk,tki->ti", state_probs, state_means)
    deviation = state_means - mean[:, None, :]
    covariance = np.einsum("tk,kij->tij", state_probs, conditionals.covariances)
    covariance += np.einsum("tki,tkj->tij", state_probs[:, :, None] * deviation, deviation)
    covariance = 0.5 * (covariance + np.swapaxes(covariance, 1, 2))
    return mean, covariance


def predict_follower(params, leader, leader_dims, follower_dims) -> FollowerPrediction:
    """GMR prediction of ``follower_dims`` for every row of ``leader`` (T, len(leader_dims)).

    Works for :class:`HMMParams` and :class:`HSMMParams`; the filter is causal, so row t of
    the result uses only ``leader[: t + 1]``.
    """
    leader_idx, follower_idx = _split_dims(params, leader_dims, follower_dims)
    obs = check_leader(leader, leader_idx.size)
    leader_model = params.marginal(leader_idx)
    log_emission = gaussian.log_density(obs, leader_model.means, leader_model.covariances)
    state_probs = inference.filter_states(leader_model, log_emission).state_probs
    conditionals = gaussian.condition(params.means, params.covariances, leader_idx, follower_idx)
    mean, covariance = mix_conditionals(state_probs, obs, conditionals)
    return FollowerPrediction(mean=mean, covariance=covariance, state_probs=state_probs)


@numba.njit(cache=True)
def _mix_row(h, x, gain, offset, cond_cov):  # pragma: no cover - compiled
    n_states, n_target, n_given = gain.shape
    state_means = np.empty((n_states, n_target))
    mean = np.zeros(n_target)
    for k in range(n_states):
        for i in range(n_target):
            s = offset[k, i]
            for j in range(n_given):
                s += gain[k, i, j] * x[j]
            state_means[k, i] = s
            mean[i] += h[k] * s
    cov = np.zeros((n_target, n_target))
    dev = np.empty(n_target)
    for k in range(n_states):
        for i in range(n_target):
            dev[i] = state_means[k, i] - mean[i]
        for i in range(n_target):
            for j in range(i + 1):
                cov[i, j] += h[k] * (cond_cov[k, i, j] + dev[i] * dev[j])
    for i in range(n_target):
        for j in range(i):
            cov[j, i] = cov[i, j]
    return mean, cov


class StreamingPredictor:
    """Online GMR: one leader observation in, the follower prediction for that step out.

    Cholesky factors of the leader marginal and the conditioning gains are computed once
    here; :meth:`step` does constant work per observation and equals
    :func:`predict_follower` on the same sequence.
    """

    def __init__(self, params, leader_dims, follower_dims):
        leader_idx, follower_idx = _split_dims(params, leader_dims, follower_dims)
        self.params = params
        self.leader_dims = leader_idx
        self.follower_dims = follower_idx
        self.leader_model = params.marginal(leader_idx)
        self._means = read_only(self.leader_model.means)  # EM's kernel signature
        self._chol = np.ascontiguousarray(gaussian.cholesky(self.leader_model.covariances))
        cond = gaussian.condition(params.means, params.covariances, leader_idx, follower_idx)
        self._gain = np.ascontiguousarray(cond.gain)
        self._offset = np.ascontiguousarray(cond.offset)
        self._cond_cov = np.ascontiguousarray(cond.covariances)

    def reset(self) -> StreamingState:
        """The state before any observation."""
        return StreamingState(
            filter_state=inference.filter_init(self.leader_model),
            state_probs=np.array(self.leader_model.initial_probs),
            log_likelihood=0.0,
            n_steps=0,
        )

    def step(
        self, state: StreamingState, leader_row
    ) -> tuple[StreamingState, np.ndarray, np.ndarray]:
        """One leader observation (d_l,) in: ``(new_state, mean (d_f,), cov (d_f, d_f))``."""
        x = np.ascontiguousarray(leader_row, dtype=float)  # one kernel signature
        if x.shape != (self.leader_dims.size,):
            raise ValueError(
                f"leader_row must have shape ({self.leader_dims.size},), found {x.shape}"
            )
        if not all(map(math.isfinite, x.tolist())):  # a third of np.isfinite's cost here
            raise ValueError(
                f"leader_row at step {state.n_steps} contains NaN or inf: {x.tolist()}"
            )
        log_emission = _kernels.gaussian_log_density(x[None, :], self._means, self._chol)[0]
        # the row is the leader model's own log-densities of a finite observation
        filter_state, state_probs, increment = inference.filter_step(
            self.leader_model, state.filter_state, log_emission, check=False
        )
        mean, cov = _mix_row(state_probs, x, self._gain, self._offset, self._cond_cov)
        new_state = StreamingState(filter_state, state_probs,
                                   state.log_likelihood + float(increment), state.n_steps + 1)
        return new_state, mean, cov
