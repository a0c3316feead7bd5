"""Gaussian utilities and parameter containers (the lead's shared modules)."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hsmm_study.models.gaussian import cholesky, condition, log_density, marginal
from hsmm_study.models.params import HMMParams, HSMMParams


def _random_gaussians(rng, n_states=3, n_dims=4):
    means = rng.normal(size=(n_states, n_dims))
    a = rng.normal(size=(n_states, n_dims, n_dims))
    covariances = a @ np.swapaxes(a, 1, 2) + 0.5 * np.eye(n_dims)
    return means, covariances


def test_log_density_matches_scipy(rng):
    means, covariances = _random_gaussians(rng)
    X = rng.normal(size=(7, 4))
    got = log_density(X, means, covariances)
    want = np.stack(
        [multivariate_normal(means[k], covariances[k]).logpdf(X) for k in range(3)], axis=1
    )
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_conditioning_equals_closed_form(rng):
    means, covariances = _random_gaussians(rng, n_states=2, n_dims=5)
    given, target = [0, 2], [1, 3, 4]
    cond = condition(means, covariances, given, target)
    x = rng.normal(size=(3, 2))
    for k in range(2):
        s_gg = covariances[k][np.ix_(given, given)]
        s_tg = covariances[k][np.ix_(target, given)]
        s_tt = covariances[k][np.ix_(target, target)]
        mean = means[k, target] + (s_tg @ np.linalg.inv(s_gg) @ (x - means[k, given]).T).T
        np.testing.assert_allclose(cond.mean(x)[:, k], mean, rtol=1e-10, atol=1e-12)
        cov = s_tt - s_tg @ np.linalg.inv(s_gg) @ s_tg.T
        np.testing.assert_allclose(cond.covariances[k], cov, rtol=1e-10, atol=1e-12)


def test_marginal_selects_blocks(rng):
    means, covariances = _random_gaussians(rng)
    m, c = marginal(means, covariances, [3, 1])
    np.testing.assert_array_equal(m, means[:, [3, 1]])
    np.testing.assert_array_equal(c[1], covariances[1][np.ix_([3, 1], [3, 1])])


@pytest.mark.parametrize(
    ("given", "target", "message"),
    [([0], [0, 1], "overlap"), ([], [1], "empty"), ([0, 9], [1], "out of range"),
     ([0, 0], [1], "repeated")],
)
def test_condition_rejects_bad_dims(rng, given, target, message):
    means, covariances = _random_gaussians(rng)
    with pytest.raises(ValueError, match=message):
        condition(means, covariances, given, target)


def test_cholesky_names_the_bad_state(rng):
    _, covariances = _random_gaussians(rng)
    covariances[1] = -np.eye(4)
    with pytest.raises(ValueError, match="state 1 is not positive definite"):
        cholesky(covariances)


def _hmm_kwargs(n_states=2, n_dims=2):
    return dict(
        initial_probs=np.full(n_states, 1 / n_states),
        transition_matrix=np.full((n_states, n_states), 1 / n_states),
        means=np.zeros((n_states, n_dims)),
        covariances=np.stack([np.eye(n_dims)] * n_states),
    )


def test_params_are_read_only_and_marginalise():
    params = HMMParams(**_hmm_kwargs(n_dims=3))
    with pytest.raises(ValueError):
        params.means[0, 0] = 1.0
    assert params.marginal([0, 2]).n_dims == 2
    assert params.n_states == 2


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"initial_probs": np.array([0.7, 0.7])}, "initial_probs must sum to 1"),
        ({"transition_matrix": np.array([[1.0, 0.0]])}, "transition_matrix must have shape"),
        ({"means": np.full((2, 2), np.nan)}, "means contains NaN"),
        ({"covariances": np.stack([np.eye(2), [[1.0, 2.0], [0.0, 1.0]]])}, "symmetric"),
        ({"initial_probs": np.array([1.5, -0.5])}, "negative"),
    ],
)
def test_hmm_params_validation(change, message):
    with pytest.raises(ValueError, match=message):
        HMMParams(**{**_hmm_kwargs(), **change})


def test_hsmm_params_validation():
    kwargs = _hmm_kwargs()
    kwargs["transition_matrix"] = np.array([[0.0, 1.0], [1.0, 0.0]])
    logpmf = np.log(np.full((2, 4), 0.25))
    assert HSMMParams(**kwargs, duration_logpmf=logpmf).max_duration == 4
    with pytest.raises(ValueError, match="zero diagonal"):
        HSMMParams(**{**kwargs, "transition_matrix": np.full((2, 2), 0.5)},
                   duration_logpmf=logpmf)
    with pytest.raises(ValueError, match="duration_logpmf must have shape"):
        HSMMParams(**kwargs, duration_logpmf=np.log(np.full((3, 4), 0.25)))
    with pytest.raises(ValueError, match="needs duration_logpmf"):
        HSMMParams(**kwargs)
