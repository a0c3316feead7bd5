"""Full-covariance Gaussians, batched over states: log-densities, marginals, conditioning.

Every function takes ``means`` (K, D) and ``covariances`` (K, D, D). Work is done with
one Cholesky factor per state; no explicit inverse is ever formed.
"""

from typing import NamedTuple

import numpy as np
from scipy.linalg import cho_solve, solve_triangular

_LOG_2PI = np.log(2.0 * np.pi)


class ConditionalGaussians(NamedTuple):
    """Per-state conditionals ``p(y | x) = N(offset_k + gain_k x, covariances_k)``."""

    gain: np.ndarray  # (K, d_target, d_given)  = Σ_tg Σ_gg⁻¹
    offset: np.ndarray  # (K, d_target)          = μ_t − gain μ_g
    covariances: np.ndarray  # (K, d_target, d_target) = Σ_tt − gain Σ_gt

    def mean(self, x: np.ndarray) -> np.ndarray:
        """Conditional means for observations ``x`` (T, d_given): shape (T, K, d_target).

        Equal to ``μ_t + Σ_tg Σ_gg⁻¹ (x − μ_g)`` per state.
        """
        return self.offset[None] + np.einsum("kij,tj->tki", self.gain, np.atleast_2d(x))


def cholesky(covariances: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors (K, D, D); a ``ValueError`` names the first state that is not
    positive definite."""
    covariances = np.asarray(covariances, dtype=float)
    try:
        return np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError:
        for k, cov in enumerate(covariances):
            try:
                np.linalg.cholesky(cov)
            except np.linalg.LinAlgError:
                eig = np.linalg.eigvalsh(0.5 * (cov + cov.T)).min()
                raise ValueError(
                    f"covariance of state {k} is not positive definite "
                    f"(smallest eigenvalue {eig:.3g}); increase reg"
                ) from None
        raise


def log_density(
    X: np.ndarray,
    means: np.ndarray,
    covariances: np.ndarray,
    chol: np.ndarray | None = None,
) -> np.ndarray:
    """Log-density of every row of ``X`` (T, D) under every state: shape (T, K).

    Pass ``chol`` (the output of :func:`cholesky`) to reuse factors across calls.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    means = np.asarray(means, dtype=float)
    if X.shape[1] != means.shape[1]:
        raise ValueError(
            f"observations have {X.shape[1]} dims, the Gaussians {means.shape[1]}"
        )
    if chol is None:
        chol = cholesky(covariances)
    n_states, n_dims = means.shape
    out = np.empty((X.shape[0], n_states))
    for k in range(n_states):
        z = solve_triangular(chol[k], (X - means[k]).T, lower=True, check_finite=False)
        log_det = 2.0 * np.log(np.diagonal(chol[k])).sum()
        out[:, k] = -0.5 * (n_dims * _LOG_2PI + log_det + np.einsum("ij,ij->j", z, z))
    return out


def check_dims(dims, n_dims: int, name: str) -> np.ndarray:
    """``dims`` as a 1-D int array; ``ValueError`` if empty, not integer, repeated or out of
    range for ``n_dims``."""
    arr = np.asarray(dims)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of indices, found {dims!r}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must hold integer indices, found dtype {arr.dtype}")
    arr = arr.astype(np.intp)
    if arr.min() < 0 or arr.max() >= n_dims:
        raise ValueError(f"{name} {arr.tolist()} out of range: the model has {n_dims} dims")
    if np.unique(arr).size != arr.size:
        raise ValueError(f"{name} {arr.tolist()} has repeated indices")
    return arr


def marginal(means: np.ndarray, covariances: np.ndarray, dims) -> tuple[np.ndarray, np.ndarray]:
    """Means (K, d) and covariances (K, d, d) of the marginal over ``dims``."""
    dims = check_dims(dims, means.shape[1], "dims")
    return means[:, dims], covariances[:, dims][:, :, dims]


def condition(
    means: np.ndarray, covariances: np.ndarray, given_dims, target_dims
) -> ConditionalGaussians:
    """Per-state Gaussian conditionals of ``target_dims`` given ``given_dims``."""
    n_dims = means.shape[1]
    given = check_dims(given_dims, n_dims, "given_dims")
    target = check_dims(target_dims, n_dims, "target_dims")
    if np.intersect1d(given, target).size:
        raise ValueError(
            f"given_dims {given.tolist()} and target_dims {target.tolist()} overlap"
        )
    sigma_gg = covariances[:, given][:, :, given]
    sigma_gt = covariances[:, given][:, :, target]
    sigma_tt = covariances[:, target][:, :, target]
    chol = cholesky(sigma_gg)
    n_states = means.shape[0]
    gain = np.empty((n_states, target.size, given.size))
    cond_cov = np.empty((n_states, target.size, target.size))
    for k in range(n_states):
        solved = cho_solve((chol[k], True), sigma_gt[k], check_finite=False)  # Σ_gg⁻¹ Σ_gt
        gain[k] = solved.T
        cond_cov[k] = sigma_tt[k] - sigma_gt[k].T @ solved
        cond_cov[k] = 0.5 * (cond_cov[k] + cond_cov[k].T)
    offset = means[:, target] - np.einsum("kij,kj->ki", gain, means[:, given])
    return ConditionalGaussians(gain=gain, offset=offset, covariances=cond_cov)
