"""Remaining validation errors of the models layer and the fit's structural guarantees:
one Cholesky per state per iteration, ``reg`` applied once, ``max_duration`` fixed at fit
time, and at most one decrease warning per fit."""

import logging

import numpy as np
import pytest

from hsmm_study.models import em, gaussian
from hsmm_study.models import inference as inf
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM, default_max_duration
from hsmm_study.models.params import HMMParams, HSMMParams
from tests.models.helpers import left_to_right_hsmm, random_hmm, sample_left_to_right_demos
from tests.models.test_gaussian_params import _hmm_kwargs


def test_params_shape_and_value_errors():
    with pytest.raises(ValueError, match=r"means must have 2 dims, found shape \(2,\)"):
        HMMParams(**{**_hmm_kwargs(), "means": np.zeros(2)})
    empty = dict(initial_probs=np.zeros(0), transition_matrix=np.zeros((0, 0)),
                 means=np.zeros((0, 2)), covariances=np.zeros((0, 2, 2)))
    with pytest.raises(ValueError, match="a model needs at least one state"):
        HMMParams(**empty)
    hsmm = {**_hmm_kwargs(), "transition_matrix": np.array([[0.0, 1.0], [1.0, 0.0]])}
    logpmf = np.log(np.full((2, 3), 1 / 3))
    for bad_value in (np.nan, np.inf):
        bad = logpmf.copy()
        bad[1, 2] = bad_value
        with pytest.raises(ValueError, match=r"duration_logpmf contains NaN or \+inf"):
            HSMMParams(**hsmm, duration_logpmf=bad)


def test_gaussian_dims_errors():
    means, covariances = np.zeros((2, 3)), np.stack([np.eye(3)] * 2)
    with pytest.raises(ValueError, match="observations have 2 dims, the Gaussians 3"):
        gaussian.log_density(np.zeros((4, 2)), means, covariances)
    # float indices used to be truncated silently; they are an error now
    with pytest.raises(ValueError, match="dims must hold integer indices, found dtype float64"):
        gaussian.marginal(means, covariances, [0.0, 1.5])
    with pytest.raises(ValueError, match="non-empty 1-D"):
        gaussian.marginal(means, covariances, [[0, 1]])
    params = random_hmm(np.random.default_rng(0), n_states=2, n_dims=3)
    with pytest.raises(ValueError, match="integer indices"):
        params.marginal(np.array([True, False, True]))


def test_filter_step_rejects_nan_and_inf_rows():
    params = random_hmm(np.random.default_rng(1), n_states=2, n_dims=2)
    state = inf.filter_init(params)
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match=r"log_emission_row contains NaN or \+inf"):
            inf.filter_step(params, state, np.array([0.0, bad]))
    with pytest.raises(TypeError, match="HMMParams or HSMMParams, found str"):
        inf.filter_init("params")


def _demos(n_demos=4, seed=2):
    return sample_left_to_right_demos(left_to_right_hsmm(), n_demos, np.random.default_rng(seed))


def test_non_finite_log_likelihood_stops_the_fit(monkeypatch):
    X, lengths, _ = _demos()
    real = GaussianHMM._e_step

    def broken(self, log_b, starts, ends, state):
        post = real(self, log_b, starts, ends, state)
        return post._replace(log_likelihood=post.log_likelihood * np.nan)

    monkeypatch.setattr(GaussianHMM, "_e_step", broken)
    with pytest.raises(ValueError, match="log-likelihood became nan at iteration 0; "
                                         "increase reg"):
        GaussianHMM(3).fit(X, lengths)


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_one_cholesky_and_one_reg_per_iteration(model_class, monkeypatch):
    X, lengths, _ = _demos()
    calls = {"cholesky": 0, "reg": 0}
    real_cholesky, real_reg = em.cholesky, em.regularised_covariances

    def counting_cholesky(covariances):
        calls["cholesky"] += 1
        return real_cholesky(covariances)

    def counting_reg(covariances, reg):
        calls["reg"] += 1
        return real_reg(covariances, reg)

    monkeypatch.setattr(em, "cholesky", counting_cholesky)
    monkeypatch.setattr(em, "regularised_covariances", counting_reg)
    kwargs = {"max_duration": 40} if model_class is GaussianHSMM else {}
    model = model_class(3, n_iter=6, tol=-np.inf, reg=1e-3, **kwargs).fit(X, lengths)
    assert model.monitor_.n_iter == 6
    assert calls["cholesky"] == 6  # one batched factorisation of the K covariances each
    assert calls["reg"] == 1 + 6  # the k-bins initialisation plus every M-step


def test_reg_is_added_once_to_the_weighted_covariance():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(50, 2))
    weights = rng.dirichlet(np.ones(3), size=50)
    means, covariances = em.weighted_gaussians(X, weights, reg=0.25)
    for k in range(3):
        w = weights[:, k] / weights[:, k].sum()
        centred = X - w @ X
        expected = (w[:, None] * centred).T @ centred + 0.25 * np.eye(2)
        np.testing.assert_allclose(covariances[k], expected, rtol=1e-10)
        np.testing.assert_allclose(means[k], w @ X, rtol=1e-10)


def test_max_duration_is_fixed_at_fit_time_and_never_taken_from_inference_input():
    X, lengths, _ = _demos(n_demos=5)
    model = GaussianHSMM(3, n_iter=3).fit(X, lengths)
    bins = np.asarray(lengths) / 3  # k-bins segment lengths: twice their mean + 5 sd
    expected = min(int(np.ceil(2 * bins.mean() + 5 * bins.std())), int(np.max(lengths)))
    assert model.max_duration is None  # the hyperparameter is left as given
    assert model.params_.max_duration == expected
    long = np.vstack([X] * 3)  # one sequence far longer than any training demo
    assert np.isfinite(model.score(long))
    model.predict(long)
    model.predict_proba(long)
    assert model.params_.max_duration == expected
    state = inf.filter_init(model.params_)
    assert state.probs.shape == (3, expected)
    fixed = GaussianHSMM(3, n_iter=3, max_duration=17).fit(X, lengths)
    assert fixed.params_.max_duration == 17
    # refitting on other data chooses again (nothing of the first fit is kept)
    short = [length // 2 for length in lengths]
    X_short = np.vstack([X[a : a + n] for a, n in zip(np.cumsum([0, *lengths[:-1]]), short,
                                                        strict=True)])
    model.fit(X_short, short)
    # EM starts from the rule's value again (and may grow it: its durations reach the cap)
    assert model.monitor_.max_durations[0] == default_max_duration(short, 3) < expected
    assert model.params_.max_duration == model.max_duration_ == model.monitor_.max_durations[-1]


def test_default_max_duration_is_capped_by_the_longest_demo():
    assert default_max_duration([30, 30, 30], 1) == 30  # 2 x 30 would exceed every demo
    assert default_max_duration([40, 40], 4) == 20
    assert default_max_duration([10, 50], 2) == 50  # mean 15, sd 10: ceil(30 + 50) -> 50


def test_decrease_warning_is_logged_once_per_fit(caplog, monkeypatch):
    X, lengths, _ = _demos(n_demos=3)
    real = em.weighted_gaussians
    calls = {"n": 0}

    def sabotaged(X, weights, reg, means=None, covs=None, moments=None, prior=None):
        calls["n"] += 1
        out_means, out_covs = real(X, weights, reg, means, covs, moments=moments, prior=prior)
        return (out_means + 3.0, out_covs) if calls["n"] in (3, 5) else (out_means, out_covs)

    monkeypatch.setattr(em, "weighted_gaussians", sabotaged)
    monkeypatch.setattr(em, "_DECREASE_WARNED", False)
    with caplog.at_level(logging.WARNING, logger="hsmm_study.models.em"):
        GaussianHMM(3, n_iter=6, tol=-np.inf, reg=1e-3).fit(X, lengths)
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING
                and "decreased" in r.getMessage()]
    assert len(warnings) == 1
    message = warnings[0].getMessage()
    assert "EM objective decreased in 2 of 6 iterations (first at iteration 2;" in message
    assert "with the MAP M-step this is round-off or a bug" in message


def test_fits_inside_one_single_thread_block_set_the_thread_limit_once(monkeypatch):
    import contextlib

    calls = []

    @contextlib.contextmanager
    def counting(limits):
        calls.append(limits)
        yield

    monkeypatch.setattr(em, "threadpool_limits", counting)
    X, lengths, _ = _demos(n_demos=4)
    GaussianHSMM(3, n_iter=2, max_duration=20).fit(X, lengths)
    assert calls == [1]
    with em.single_thread():
        for _ in range(3):
            GaussianHSMM(3, n_iter=2, max_duration=20).fit(X, lengths)
    assert calls == [1, 1]
