"""Covariance regularisation: relative to each dimension's variance (unit-free) or absolute."""

import logging

import numpy as np
import pytest

from hsmm_study.models import em
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM
from tests.models.helpers import left_to_right_hsmm, sample_left_to_right_demos

# metres -> millimetres on positions, per frame -> per second (30 Hz) on velocities
UNIT_CHANGE = np.array([1000.0, 1000.0, 30.0, 30.0])
OFFSET = np.array([250.0, -40.0, 0.0, 0.0])


def _demos(seed=5, n_demos=8):
    truth = left_to_right_hsmm(n_dims=4, mean_durations=(10.0, 14.0, 12.0),
                               std_durations=(2.0, 2.0, 2.0), max_duration=30)
    X, lengths, _ = sample_left_to_right_demos(truth, n_demos, np.random.default_rng(seed))
    X[:, 2:] *= 0.01  # velocity-like dims, variance ~1e-3 of the positions'
    return X, lengths


def _fit(model_class, X, lengths, **kwargs):
    extra = {"max_duration": 30} if model_class is GaussianHSMM else {}
    return model_class(3, n_iter=8, tol=-np.inf, **extra, **kwargs).fit(X, lengths)


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_data_relative_reg_makes_the_fit_independent_of_units(model_class):
    X, lengths = _demos()
    Y = X * UNIT_CHANGE + OFFSET
    a = _fit(model_class, X, lengths)
    b = _fit(model_class, Y, lengths)
    np.testing.assert_allclose(b.params_.means, a.params_.means * UNIT_CHANGE + OFFSET,
                               rtol=1e-7, atol=1e-7 * np.abs(OFFSET).max())
    scale = np.outer(UNIT_CHANGE, UNIT_CHANGE)
    np.testing.assert_allclose(b.params_.covariances, a.params_.covariances * scale,
                               rtol=1e-6, atol=1e-9 * scale.max())
    np.testing.assert_allclose(b.params_.transition_matrix, a.params_.transition_matrix,
                               atol=1e-8)
    np.testing.assert_allclose(b.predict_proba(Y, lengths), a.predict_proba(X, lengths),
                               atol=1e-7)
    # the log-likelihood moves by the Jacobian of the unit change only
    jacobian = X.shape[0] * np.log(UNIT_CHANGE).sum()
    np.testing.assert_allclose(b.score(Y, lengths), a.score(X, lengths) - jacobian, rtol=1e-9)
    if model_class is GaussianHSMM:
        np.testing.assert_allclose(np.exp(b.params_.duration_logpmf),
                                   np.exp(a.params_.duration_logpmf), atol=1e-8)


@pytest.mark.parametrize("model_class", [GaussianHMM, GaussianHSMM])
def test_absolute_reg_depends_on_units(model_class):
    """The reason for the default: the same absolute reg is a different model in mm."""
    X, lengths = _demos()
    Y = X * UNIT_CHANGE + OFFSET
    a = _fit(model_class, X, lengths, reg_scale="absolute")
    b = _fit(model_class, Y, lengths, reg_scale="absolute")
    ratio = b.params_.covariances[:, 2, 2] / a.params_.covariances[:, 2, 2]
    assert not np.allclose(ratio, UNIT_CHANGE[2] ** 2, rtol=1e-2)


def test_reg_diagonal_is_relative_to_each_variance_and_absolute_on_request(caplog):
    X = np.column_stack([np.arange(10.0), 1e-3 * np.arange(10.0), np.full(10, 7.0)])
    with caplog.at_level(logging.WARNING):
        relative = em.reg_diagonal(X, 1e-2, "data")
    np.testing.assert_allclose(relative, 1e-2 * np.array([X[:, 0].var(), X[:, 1].var(), 1.0]),
                               rtol=1e-12)
    assert "dims [2] have zero variance" in caplog.text
    np.testing.assert_array_equal(em.reg_diagonal(X, 1e-2, "absolute"), [1e-2] * 3)
    given = np.array([4.0, 0.5, 2.0])
    np.testing.assert_allclose(em.reg_diagonal(X, 1e-2, given), 1e-2 * given, rtol=1e-12)
    with pytest.raises(ValueError, match=r"one variance per dimension \(3\), found shape \(2,\)"):
        em.reg_diagonal(X, 1e-2, given[:2])


def test_given_variances_regularise_several_models_alike():
    """An array reg_scale (a training set's variances) replaces each fit's own variances."""
    X, lengths = _demos()
    own = _fit(GaussianHSMM, X, lengths)
    given = _fit(GaussianHSMM, X, lengths, reg_scale=X.var(axis=0))
    np.testing.assert_allclose(given.params_.covariances, own.params_.covariances, rtol=1e-10)
    wider = _fit(GaussianHSMM, X, lengths, reg_scale=4 * X.var(axis=0))
    np.testing.assert_allclose(wider.reg_diagonal_, 4 * own.reg_diagonal_, rtol=1e-12)


def _recorded_regs(monkeypatch):
    seen = []
    original = em.regularised_covariances

    def recording(covariances, reg):
        seen.append(np.array(reg, dtype=float))
        return original(covariances, reg)

    monkeypatch.setattr(em, "regularised_covariances", recording)
    return seen


def test_init_then_squared_schedule(monkeypatch):
    """``init_then_squared``: reg at k-bins, reg**2 per M-step (the reference's pbdlib)."""
    X, lengths = _demos()
    seen = _recorded_regs(monkeypatch)
    model = _fit(GaussianHSMM, X, lengths, reg=1e-2, reg_schedule="init_then_squared")
    first = em.reg_diagonal(X, 1e-2, "data")
    np.testing.assert_allclose(seen[0], first, rtol=1e-12)
    for later in seen[1:]:
        np.testing.assert_allclose(later, 1e-2 * first, rtol=1e-12)
    assert len(seen) == 1 + model.monitor_.n_iter  # k-bins, then one M-step per iteration
    np.testing.assert_allclose(model.reg_diagonal_, 1e-2 * first, rtol=1e-12)
    assert model.covariance_prior_ is None
    # no prior: the monitor holds the log-likelihood itself
    np.testing.assert_array_equal(model.monitor_.history, model.monitor_.log_likelihood)


def test_constant_schedule_is_a_fixed_map_prior(monkeypatch):
    """``constant``: the MAP covariance (S_k + diag(psi)) / N_k with one fixed psi = reg x
    variance x T / K, so state k gets psi / N_k added, and sum_k N_k = T frames."""
    X, lengths = _demos()
    seen = _recorded_regs(monkeypatch)
    model = _fit(GaussianHSMM, X, lengths, reg=1e-2, reg_schedule="constant")
    psi = em.reg_diagonal(X, 1e-2, "data") * X.shape[0] / 3
    np.testing.assert_allclose(model.covariance_prior_, psi, rtol=1e-12)
    labels, _ = em.k_bins(X, *em.inference.sequence_bounds(lengths, X.shape[0]), 3)
    bin_mass = np.bincount(labels, minlength=3)
    np.testing.assert_allclose(seen[0], psi / bin_mass[:, None], rtol=1e-12)
    assert len(seen) == 1 + model.monitor_.n_iter
    for later in seen[1:]:
        mass = psi / later  # N_k, the same for every dimension
        np.testing.assert_allclose(mass, mass[:, :1] * np.ones_like(mass), rtol=1e-10)
        np.testing.assert_allclose(mass[:, 0].sum(), X.shape[0], rtol=1e-10)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"reg_scale": "metres"},
     r"reg_scale must be one of \['data', 'absolute'\] or an array of per-dimension "
     r"variances, found 'metres'"),
    ({"reg_scale": [1.0, -1.0]}, r"reg_scale as an array must be 1-d, finite and non-negative"),
    ({"reg_schedule": "pbdlib"},
     r"reg_schedule must be one of \['constant', 'init_then_squared'\], found 'pbdlib'"),
])
def test_bad_regularisation_options(kwargs, match):
    X, lengths = _demos(n_demos=3)
    with pytest.raises(ValueError, match=match):
        GaussianHSMM(3, max_duration=30, **kwargs).fit(X, lengths)
