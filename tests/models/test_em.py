"""EM of the Gaussian HMM and HSMM: monotonicity, recovery, robustness, validation."""

import logging

import numpy as np
import pytest

from hsmm_study.models import em
from hsmm_study.models import inference as inf
from hsmm_study.models.durations import NonparametricDurations
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM
from tests.models.helpers import left_to_right_hsmm, random_hsmm, sample_left_to_right_demos


def _round_off(history):
    return 1e-10 * np.abs(np.asarray(history[:-1]))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_em_never_decreases_the_log_likelihood(seed):
    rng = np.random.default_rng(seed)
    truth = random_hsmm(rng, n_states=3, n_dims=2, max_duration=8)
    X = np.vstack([inf.sample(truth, 40, random_state=seed * 10 + i).X for i in range(5)])
    lengths = [40] * 5
    models = [
        GaussianHMM(3, n_iter=15, tol=-np.inf),
        GaussianHSMM(3, n_iter=15, tol=-np.inf, max_duration=10,
                     duration_model=NonparametricDurations(floor=0.0)),
        GaussianHSMM(3, n_iter=15, tol=-np.inf, max_duration=10, duration_model="gaussian"),
    ]
    for model in models:
        history = np.array(model.fit(X, lengths).monitor_.history)
        assert history.size == 15 and not model.monitor_.converged
        assert np.all(np.diff(history) >= -_round_off(history)), type(model).__name__
        assert history[-1] > history[0]


def test_gaussian_durations_em_improves_overall():
    rng = np.random.default_rng(4)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(), 6, rng)
    model = GaussianHSMM(3, n_iter=15, tol=-np.inf, max_duration=40).fit(X, lengths)
    history = np.array(model.monitor_.history)
    assert np.all(np.isfinite(history)) and history[-1] > history[0]


def test_planted_left_to_right_hsmm_is_recovered():
    truth = left_to_right_hsmm(mean_durations=(12.0, 20.0, 15.0), std_durations=(2.0, 3.0, 2.0))
    rng = np.random.default_rng(21)
    X, lengths, states = sample_left_to_right_demos(truth, 30, rng)
    # reg relative to the data's variance (about 10 here): 1e-3 adds about 0.01
    model = GaussianHSMM(3, max_duration=40, random_state=0, reg=1e-3).fit(X, lengths)
    p = model.params_
    np.testing.assert_allclose(p.means, truth.means, atol=0.1)
    np.testing.assert_allclose(p.covariances, truth.covariances, atol=0.06)
    d = np.arange(1, 41)
    mean_d = np.exp(p.duration_logpmf) @ d
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    observed = np.array([[np.sum(states[a:b] == k) for a, b in zip(offsets[:-1], offsets[1:],
                                                                     strict=True)]
                         for k in range(3)])
    # complete segments (states 0, 1): the sample mean of the planted durations, and the
    # planted mean within three standard errors
    np.testing.assert_allclose(mean_d[:2], observed[:2].mean(axis=1), atol=0.1)
    np.testing.assert_allclose(mean_d[:2], [12.0, 20.0], atol=3 * 3.0 / np.sqrt(30))
    # the last state is only ever seen right-censored (still running at each demo's end),
    # so its duration can only be bounded from below
    assert mean_d[2] >= observed[2].mean() - 0.1
    assert p.transition_matrix[0, 1] > 0.95 and p.transition_matrix[1, 2] > 0.95
    assert np.mean(model.predict(X, lengths) == states) > 0.97


def test_left_to_right_training_keeps_structure():
    rng = np.random.default_rng(3)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(), 5, rng)
    hmm = GaussianHMM(3, left_to_right=True).fit(X, lengths)
    A = hmm.params_.transition_matrix
    assert np.all(np.tril(A, -1) == 0) and np.all(np.triu(A, 2) == 0)
    np.testing.assert_array_equal(hmm.params_.initial_probs, [1.0, 0.0, 0.0])
    hsmm = GaussianHSMM(3, max_duration=40, left_to_right=True).fit(X, lengths)
    A = hsmm.params_.transition_matrix
    np.testing.assert_array_equal(A != 0, [[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    np.testing.assert_array_equal(hsmm.params_.initial_probs, [1.0, 0.0, 0.0])


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_robust_tiny_reg_many_demos_and_constant_dims(model_class):
    rng = np.random.default_rng(8)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(n_dims=3), 64, rng)
    X[:, 2] = 0.0  # a zero-velocity dimension
    kwargs = {"max_duration": 40} if model_class is GaussianHSMM else {}
    model = model_class(3, n_iter=10, reg=1e-8, **kwargs).fit(X, lengths)
    assert len(lengths) >= 60
    assert np.all(np.isfinite(model.monitor_.history))
    for name in ("initial_probs", "transition_matrix", "means", "covariances"):
        assert np.all(np.isfinite(getattr(model.params_, name)))
    assert np.isfinite(model.score(X[:50]))
    outlier = X[:30].copy()
    outlier[10] = 1e6
    assert np.isfinite(model.score(outlier))


def test_state_without_data_keeps_previous_emissions(caplog):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(20, 2))
    weights = np.zeros((20, 3))
    weights[:10, 0] = 1.0
    weights[10:, 1] = 1.0
    prev_means = np.arange(6.0).reshape(3, 2)
    prev_covs = np.tile(2.0 * np.eye(2), (3, 1, 1))
    with caplog.at_level(logging.WARNING):
        means, covs = em.weighted_gaussians(X, weights, 1e-3, prev_means, prev_covs)
    assert "no data" in caplog.text
    np.testing.assert_array_equal(means[2], prev_means[2])
    np.testing.assert_array_equal(covs[2], prev_covs[2])
    np.testing.assert_allclose(means[0], X[:10].mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(covs[1], np.cov(X[10:].T, bias=True) + 1e-3 * np.eye(2),
                               rtol=1e-12)
    np.testing.assert_array_equal(em.normalise_rows(np.zeros((1, 2)), [[0.3, 0.7]]),
                                  [[0.3, 0.7]])
    with pytest.raises(ValueError, match=r"states \[2\] have no data to initialise"):
        em.weighted_gaussians(X, weights, 1e-3)


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_state_without_data_in_a_fit_keeps_its_parameters(model_class, caplog, monkeypatch):
    rng = np.random.default_rng(1)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(), 4, rng)
    real = model_class._e_step

    def starve_state_2(self, log_b, starts, ends, state):
        post = real(self, log_b, starts, ends, state)
        gamma = post.state_probs.copy()
        gamma[:, 2] = 0.0
        fields = {"state_probs": gamma}
        if hasattr(post, "duration_counts"):
            fields["duration_counts"] = post.duration_counts * (np.arange(3) != 2)[:, None]
            fields["censored_counts"] = post.censored_counts * (np.arange(3) != 2)[:, None]
        return post._replace(**fields)

    monkeypatch.setattr(model_class, "_e_step", starve_state_2)
    kwargs = {"max_duration": 40} if model_class is GaussianHSMM else {}
    with caplog.at_level(logging.INFO):
        model = model_class(3, n_iter=5, tol=-np.inf, **kwargs).fit(X, lengths)
    assert "received no data" in caplog.text
    labels, _ = em.k_bins(X, *inf.sequence_bounds(lengths, X.shape[0]), 3)
    np.testing.assert_allclose(model.params_.means[2], X[labels == 2].mean(axis=0), rtol=1e-12)
    assert np.all(np.isfinite(model.monitor_.history))
    assert np.all(np.isfinite(model.params_.covariances))


def test_monitor_logs_a_decrease(caplog, monkeypatch):
    rng = np.random.default_rng(2)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(), 3, rng)
    real = em.weighted_gaussians
    calls = {"n": 0}

    def sabotaged(X, weights, reg, means=None, covs=None, moments=None, prior=None):
        calls["n"] += 1
        out_means, out_covs = real(X, weights, reg, means, covs, moments=moments, prior=prior)
        return (out_means + 3.0, out_covs) if calls["n"] == 3 else (out_means, out_covs)

    monkeypatch.setattr(em, "weighted_gaussians", sabotaged)
    monkeypatch.setattr(em, "_DECREASE_WARNED", False)
    with caplog.at_level(logging.INFO, logger="hsmm_study.models.em"):
        GaussianHMM(3, n_iter=5, tol=-np.inf).fit(X, lengths)
        calls["n"] = 0
        GaussianHMM(3, n_iter=5, tol=-np.inf).fit(X, lengths)
    records = [r for r in caplog.records if "decreased in 1 of 5 iterations" in r.getMessage()]
    # The first fit of the process warns, later ones log the same finding at INFO.
    assert [r.levelno for r in records] == [logging.WARNING, logging.INFO]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_states": 0}, "n_states must be an integer >= 1, found 0"),
        ({"n_states": 2.5}, "n_states"),
        ({"n_iter": 0}, "n_iter must be an integer >= 1, found 0"),
        ({"tol": float("nan")}, "tol must be a real number"),
        ({"reg": 0.0}, "reg must be positive and finite, found 0.0"),
        ({"reg": -1e-3}, "reg must be positive"),
        ({"left_to_right": "yes"}, "left_to_right must be True or False"),
        ({"max_duration": 0}, "max_duration must be an integer >= 1, found 0"),
        ({"duration_model": "poisson"}, "'poisson'"),
        ({"duration_model": 3}, "duration_model must be"),
    ],
)
def test_bad_hyperparameters(kwargs, match):
    params = {"n_states": 2, **kwargs}
    X = np.random.default_rng(0).normal(size=(20, 2))
    with pytest.raises(ValueError, match=match):
        GaussianHSMM(**params).fit(X, [10, 10])


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_bad_data(model_class):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(30, 2))
    model = model_class(8)
    with pytest.raises(ValueError, match="demo 3 has 4 frames; n_states=8 needs at least 8"):
        model.fit(X, [8, 9, 9, 4])
    with pytest.raises(ValueError, match="lengths sum to 29, but there are 30 samples"):
        model.fit(X, [10, 19])
    bad = X.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or inf.*row 7"):
        model.fit(bad, [30])
    bad[7, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        model.fit(bad, [30])
    with pytest.raises(ValueError, match=r"2-d array \(T, D\), found shape \(30,\)"):
        model.fit(X[:, 0], [30])
    with pytest.raises(ValueError, match="real numbers"):
        model.fit(np.array([["a", "b"]] * 10), [10])
    with pytest.raises(ValueError, match="not fitted"):
        model.score(X)
    fitted = model_class(2).fit(X, [15, 15])
    with pytest.raises(ValueError, match="X has 3 dims; the model was fitted on 2"):
        fitted.score(rng.normal(size=(5, 3)))


def test_fitted_model_api():
    rng = np.random.default_rng(5)
    X, lengths, _ = sample_left_to_right_demos(left_to_right_hsmm(), 4, rng)
    model = GaussianHSMM(3, max_duration=40, random_state=7).fit(X, lengths)
    assert model.n_states == 3 and model.max_duration == 40  # hyperparameters unchanged
    log_b = inf.log_emission(model.params_, X)
    np.testing.assert_allclose(model.score(X, lengths), inf.score(model.params_, log_b, lengths),
                               rtol=1e-12)
    assert model.monitor_.converged  # so the last E-step scored the fitted parameters
    np.testing.assert_allclose(model.monitor_.log_likelihood[-1], model.score(X, lengths),
                               rtol=1e-10)
    # the objective: log-likelihood + the covariance log-prior -1/2 sum_k tr(Psi Sigma_k^-1)
    psi = model.covariance_prior_
    np.testing.assert_allclose(psi, model.reg_diagonal_ * len(X) / 3, rtol=1e-12)
    log_prior = -0.5 * sum(np.sum(psi * np.diag(np.linalg.inv(c)))
                           for c in model.params_.covariances)
    np.testing.assert_allclose(model.monitor_.history[-1], model.score(X, lengths) + log_prior,
                               rtol=1e-10)
    np.testing.assert_allclose(model.predict_proba(X, lengths).sum(axis=1), 1.0, rtol=1e-9)
    np.testing.assert_array_equal(model.sample(30).X, model.sample(30).X)
    assert model.sample(30, random_state=1).X.shape == (30, 2)
    # means, covariances, initial (K-1), transitions (K-2 per row), Gaussian durations (2K)
    assert model.n_parameters() == 3 * 2 + 3 * 3 + 2 + 3 * 1 + 2 * 3
    strict = GaussianHSMM(3, max_duration=40, left_to_right=True).fit(X, lengths)
    assert strict.n_parameters() == 3 * 2 + 3 * 3 + 0 + 0 + 2 * 3
    hmm = GaussianHMM(3).fit(X, lengths)
    assert hmm.n_parameters() == 3 * 2 + 3 * 3 + 2 + 3 * 2
    assert GaussianHMM(3, left_to_right=True).fit(X, lengths).n_parameters() == 15 + 0 + 2
