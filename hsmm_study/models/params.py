"""Fitted model parameters as frozen, validated dataclasses.

Arrays are copied and made read-only on construction, so a params object can be shared
between threads, processes and controllers without defensive copies.
"""

from dataclasses import dataclass, fields, replace

import numpy as np

from hsmm_study.models.gaussian import cholesky, marginal

_PROB_ATOL = 1e-8


def _frozen_array(value, name: str, ndim: int) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dims, found shape {arr.shape}")
    if not np.all(np.isfinite(arr)) and name != "duration_logpmf":
        raise ValueError(f"{name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _check_distribution(probs: np.ndarray, name: str) -> None:
    if np.any(probs < -_PROB_ATOL):
        raise ValueError(f"{name} has negative entries (min {probs.min():.3g})")
    sums = probs.sum(axis=-1)
    bad = np.flatnonzero(np.abs(np.atleast_1d(sums) - 1.0) > 1e-6)
    if bad.size:
        raise ValueError(
            f"{name} must sum to 1 along its last axis; row {bad[0]} sums to "
            f"{np.atleast_1d(sums)[bad[0]]:.6g}"
        )


def check_params(params) -> None:
    """``TypeError`` unless ``params`` is an :class:`HMMParams` (or :class:`HSMMParams`)."""
    if not isinstance(params, HMMParams):
        raise TypeError(f"params must be HMMParams or HSMMParams, found {type(params).__name__}")


@dataclass(frozen=True, eq=False)
class HMMParams:
    """Parameters of a Gaussian HMM with K states over D dims."""

    initial_probs: np.ndarray  # (K,)
    transition_matrix: np.ndarray  # (K, K), row i: p(next state | state i)
    means: np.ndarray  # (K, D)
    covariances: np.ndarray  # (K, D, D), symmetric positive definite

    def __post_init__(self):
        for f, ndim in zip(fields(HMMParams), (1, 2, 2, 3), strict=True):
            object.__setattr__(self, f.name, _frozen_array(getattr(self, f.name), f.name, ndim))
        k = self.initial_probs.shape[0]
        if k < 1:
            raise ValueError("a model needs at least one state")
        expected = {
            "transition_matrix": (k, k),
            "means": (k, self.means.shape[1]),
            "covariances": (k, self.means.shape[1], self.means.shape[1]),
        }
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(
                    f"{name} must have shape {shape} for {k} states, "
                    f"found {getattr(self, name).shape}"
                )
        _check_distribution(self.initial_probs, "initial_probs")
        _check_distribution(self.transition_matrix, "transition_matrix")
        if not np.allclose(self.covariances, np.swapaxes(self.covariances, 1, 2), atol=1e-10):
            raise ValueError("covariances must be symmetric")
        cholesky(self.covariances)  # raises naming the state that is not positive definite

    @property
    def n_states(self) -> int:
        return self.initial_probs.shape[0]

    @property
    def n_dims(self) -> int:
        return self.means.shape[1]

    def marginal(self, dims):
        """The same model with emissions restricted to ``dims`` (e.g. the leader dims)."""
        means, covariances = marginal(self.means, self.covariances, dims)
        return replace(self, means=means, covariances=covariances)


@dataclass(frozen=True, eq=False)
class HSMMParams(HMMParams):
    """An explicit-duration HSMM: an HMM without self-transitions plus a duration pmf.

    ``duration_logpmf[k, d - 1]`` is ``log p_k(d)`` for d = 1 … max_duration (−inf allowed).
    """

    duration_logpmf: np.ndarray = None  # (K, max_duration)

    def __post_init__(self):
        super().__post_init__()
        if self.duration_logpmf is None:
            raise ValueError("HSMMParams needs duration_logpmf (K, max_duration)")
        logpmf = _frozen_array(self.duration_logpmf, "duration_logpmf", 2)
        if logpmf.shape[0] != self.n_states or logpmf.shape[1] < 1:
            raise ValueError(
                f"duration_logpmf must have shape ({self.n_states}, max_duration), "
                f"found {logpmf.shape}"
            )
        if np.any(np.isnan(logpmf)) or np.any(logpmf == np.inf):
            raise ValueError("duration_logpmf contains NaN or +inf")
        _check_distribution(np.exp(logpmf), "exp(duration_logpmf)")
        object.__setattr__(self, "duration_logpmf", logpmf)
        if self.n_states > 1 and np.any(np.abs(np.diagonal(self.transition_matrix)) > _PROB_ATOL):
            raise ValueError(
                "an HSMM's transition_matrix must have a zero diagonal (durations are explicit); "
                f"found diagonal {np.diagonal(self.transition_matrix).round(6).tolist()}"
            )

    @property
    def max_duration(self) -> int:
        return self.duration_logpmf.shape[1]
