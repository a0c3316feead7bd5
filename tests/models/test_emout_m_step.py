"""The compiled parts of EM's emission M-step and objective (em.py) against numpy formulas:
the moment sums over time, the finishing of means and scatter, the regularisation and the
covariance log-prior."""

import numpy as np
import pytest

from hsmm_study.models import em


def _data(n_frames, n_dims, n_states, seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n_frames, n_dims)) * rng.uniform(0.01, 3.0, n_dims) + rng.normal(
        size=n_dims)
    weights = rng.dirichlet(np.full(n_states, 0.3), size=n_frames)
    weights[rng.random(weights.shape) < 0.2] = 0.0  # exact zeros, as EM's posteriors have
    return X, weights


@pytest.mark.parametrize(("n_frames", "n_dims", "n_states"),
                         [(1, 1, 1), (7, 2, 3), (511, 12, 4), (513, 12, 5), (1300, 5, 8),
                          (1030, 12, 19)])
def test_moment_sums_are_the_weighted_sums_over_time(n_frames, n_dims, n_states):
    """Mass, first and upper-triangle second moments of the centred data per state, for
    state counts that do not fill the four-state groups and lengths around the block."""
    X, weights = _data(n_frames, n_dims, n_states, seed=n_frames)
    centre, XcT = em.centred_outer(X)
    np.testing.assert_array_equal(centre, X.mean(axis=0))
    np.testing.assert_array_equal(XcT, (X - centre).T)
    sums = em._moment_sums(XcT, weights)
    Xc = (X - centre).astype(np.longdouble)
    W = weights.astype(np.longdouble)
    rows, cols = np.triu_indices(n_dims)
    expected = np.hstack([W.sum(axis=0)[:, None], W.T @ Xc,
                          W.T @ (Xc[:, rows] * Xc[:, cols])])
    assert sums.shape == (n_states, 1 + n_dims + n_dims * (n_dims + 1) // 2)
    scale = np.abs(W.T) @ np.hstack([np.ones((n_frames, 1)), np.abs(Xc),
                                     np.abs(Xc[:, rows] * Xc[:, cols])])
    assert np.all(np.abs(sums - expected) <= 1e-13 * scale + 1e-300)


def _finish_with_numpy(sums, centre, min_mass):
    """The finishing as numpy formulas (mirrored upper triangle, then ``- m m^T``)."""
    n_dims = centre.size
    mass = sums[:, 0]
    safe = np.where(mass < min_mass, 1.0, mass)[:, None]
    m = sums[:, 1 : 1 + n_dims] / safe
    rows, cols = np.triu_indices(n_dims)
    second = np.empty((sums.shape[0], n_dims, n_dims))
    second[:, rows, cols] = sums[:, 1 + n_dims :] / safe
    second[:, cols, rows] = sums[:, 1 + n_dims :] / safe
    return m + centre, second - m[:, :, None] * m[:, None, :], safe[:, 0]


def test_finishing_is_bitwise_the_numpy_formulas():
    """Means, scatter and masses from the sums: the same bits as the numpy formulas (the
    compiled finishing changes no fit), a state below the minimum mass divided by 1."""
    X, weights = _data(400, 12, 6, seed=5)
    weights[:, 2] = 1e-12  # below MIN_STATE_MASS in total
    centre, XcT = em.centred_outer(X)
    sums = em._moment_sums(XcT, weights)
    got = em._gaussians_from_sums(sums, centre, em.MIN_STATE_MASS)
    for a, b in zip(got, _finish_with_numpy(sums, centre, em.MIN_STATE_MASS), strict=True):
        np.testing.assert_array_equal(a, b)
    assert got[2][2] == 1.0


@pytest.mark.parametrize("reg", [0.25, np.linspace(0.1, 1.0, 4),
                                 np.arange(1.0, 13.0).reshape(3, 4)])
def test_regularised_covariances_is_bitwise_the_numpy_formula(reg):
    """Symmetrised, then ``reg`` on each diagonal (a number, per dimension, per state)."""
    rng = np.random.default_rng(1)
    covariances = rng.normal(size=(3, 4, 4))
    expected = 0.5 * (covariances + np.swapaxes(covariances, 1, 2))
    expected[:, np.arange(4), np.arange(4)] += np.broadcast_to(reg, (3, 4))
    np.testing.assert_array_equal(em.regularised_covariances(covariances, reg), expected)


@pytest.mark.parametrize("prior", [None, "psi"])
def test_weighted_gaussians_match_the_map_and_additive_formulas(prior):
    X, weights = _data(300, 4, 5, seed=2)
    psi = np.linspace(0.5, 2.0, 4)
    means, covariances = em.weighted_gaussians(X, weights, 0.3,
                                               prior=psi if prior else None)
    for k in range(5):
        n_k = weights[:, k].sum()
        mean = weights[:, k] @ X / n_k
        scatter = (weights[:, k, None] * (X - mean)).T @ (X - mean)
        added = np.diag(psi) if prior else 0.3 * n_k * np.eye(4)
        np.testing.assert_allclose(means[k], mean, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(covariances[k], (scatter + added) / n_k, rtol=1e-11,
                                   atol=1e-14)


@pytest.mark.parametrize(("n_states", "n_dims"), [(1, 1), (3, 2), (8, 12)])
def test_covariance_log_prior_is_the_solved_trace(n_states, n_dims):
    """``-1/2 sum_k ||L_k^-1 diag(sqrt(psi))||_F^2`` by forward substitution equals the
    batched solve of the same system to rounding."""
    rng = np.random.default_rng(n_dims)
    A = rng.normal(size=(n_states, n_dims, n_dims))
    covariances = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(n_dims)
    chol = np.linalg.cholesky(covariances)
    psi = rng.uniform(0.1, 5.0, n_dims)
    solved = np.linalg.solve(chol, np.broadcast_to(np.diag(np.sqrt(psi)), chol.shape))
    expected = -0.5 * np.sum(solved * solved)
    assert em.covariance_log_prior(chol, psi) == pytest.approx(expected, rel=1e-12)


def test_covariance_log_prior_names_a_bad_shape():
    with pytest.raises(ValueError, match=r"chol must have shape \(K, 3, 3\), found \(2, 2, 2\)"):
        em.covariance_log_prior(np.ones((2, 2, 2)), np.ones(3))
