"""Duration models: normalisation, M-steps, censoring helpers."""

import numpy as np
import pytest

from hsmm_study.models import durations as dm


def test_gaussian_logpmf_is_normalised_and_centred():
    logpmf = dm.gaussian_logpmf([5.0, 20.0], [1.5, 3.0], 40)
    pmf = np.exp(logpmf)
    np.testing.assert_allclose(pmf.sum(axis=1), 1.0, rtol=1e-12)
    d = np.arange(1, 41)
    np.testing.assert_allclose(pmf @ d, [5.0, 20.0], atol=0.05)
    with pytest.raises(ValueError, match="std must be positive"):
        dm.gaussian_logpmf([5.0], [0.0], 10)


def test_gaussian_m_step_recovers_mean_and_floors_std():
    d = np.arange(1, 31)
    counts = np.vstack([np.exp(-0.5 * ((d - 12) / 2.5) ** 2), (d == 7).astype(float)])
    model = dm.GaussianDurations(min_std=1.0)
    logpmf = model.m_step(counts * 3.0, dm.gaussian_logpmf([5, 5], [1, 1], 30))
    pmf = np.exp(logpmf)
    mean = pmf @ d
    std = np.sqrt(pmf @ d**2 - mean**2)
    np.testing.assert_allclose(mean, [12.0, 7.0], atol=1e-3)
    np.testing.assert_allclose(std[0], 2.5, rtol=1e-2)
    assert 0.9 < std[1] < 1.1  # a single duration still gives a pmf of width min_std
    # negligible tails are cut: every kept entry is >= 1e-12 of the row maximum, the
    # support is one contiguous run around the mean, and the rows stay normalised
    kept = np.isfinite(logpmf)
    assert np.all(kept[:, 6:9]) and not np.all(kept)
    assert np.all(pmf[kept] >= 1e-12 * np.repeat(pmf.max(axis=1), kept.sum(axis=1)))
    np.testing.assert_allclose(pmf.sum(axis=1), 1.0, rtol=1e-12)
    lo, hi = dm.duration_support(logpmf)
    assert np.all(kept.sum(axis=1) == hi - lo + 1)
    np.testing.assert_array_equal(lo, [1, 1])  # 12 - 7.4 * 2.5 < 1 and 7 - 7.4 < 1
    np.testing.assert_array_equal(hi, [30, 14])


def test_truncation_rule_and_log_hazard():
    logpmf = dm.gaussian_logpmf([50.0, 5.0], [1.0, 2.0], 120)
    cut = dm.truncate_negligible(logpmf)
    rel = logpmf - logpmf.max(axis=1, keepdims=True)
    np.testing.assert_array_equal(np.isfinite(cut), rel >= np.log(1e-12))
    np.testing.assert_allclose(np.exp(cut).sum(axis=1), 1.0, rtol=1e-12)
    # the renormalisation moves the kept entries by at most the dropped mass (~1e-12)
    np.testing.assert_allclose(cut[np.isfinite(cut)], logpmf[np.isfinite(cut)], atol=1e-11)
    lo, hi = dm.duration_support(cut)
    np.testing.assert_array_equal(lo, [43, 1])
    np.testing.assert_array_equal(hi, [57, 19])
    # log hazards are exact where the linear ones underflow (untruncated Gaussian tails)
    log_h, log_r = dm.log_hazard(logpmf)
    h, r = dm.hazard(logpmf)
    ok = (h > 1e-300) & (r > 1e-300)
    np.testing.assert_allclose(np.exp(log_h[ok]), h[ok], rtol=1e-12)
    np.testing.assert_allclose(np.exp(log_r[ok]), r[ok], rtol=1e-12)
    assert np.all(np.isfinite(log_h)) and log_h[0, 10] < -700  # h underflows there
    with pytest.raises(ValueError, match="row 1 is -inf"):
        dm.duration_support(np.array([[0.0], [-np.inf]]))


def test_state_without_counts_keeps_its_pmf():
    old = dm.gaussian_logpmf([4.0, 9.0], [1.0, 2.0], 15)
    counts = np.zeros((2, 15))
    counts[0, 5] = 2.0
    for model in (dm.GaussianDurations(), dm.NonparametricDurations(floor=0.0)):
        new = model.m_step(counts, old)
        np.testing.assert_array_equal(new[1], old[1])
        assert not np.allclose(new[0], old[0])


def test_nonparametric_floor_and_exact_mode():
    counts = np.array([[0.0, 2.0, 6.0, 0.0]])
    exact = np.exp(dm.NonparametricDurations(floor=0.0).m_step(counts, np.zeros((1, 4)) - 1))
    np.testing.assert_allclose(exact, [[0.0, 0.25, 0.75, 0.0]], atol=1e-15)
    floored = np.exp(dm.NonparametricDurations(floor=0.1).m_step(counts, np.zeros((1, 4)) - 1))
    assert floored.min() == pytest.approx(0.1 / 4)
    np.testing.assert_allclose(floored.sum(), 1.0, rtol=1e-12)
    with pytest.raises(ValueError, match="floor"):
        dm.NonparametricDurations(floor=1.0)
    with pytest.raises(ValueError, match="shape"):
        dm.NonparametricDurations().m_step(np.ones((2, 3)), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="non-negative"):
        dm.GaussianDurations().m_step(-np.ones((1, 4)), np.zeros((1, 4)))


def test_survival_hazard_and_censored_spreading():
    rng = np.random.default_rng(0)
    pmf = rng.dirichlet(np.ones(6), size=3)
    logpmf = np.log(pmf)
    surv = dm.survival(logpmf)
    np.testing.assert_allclose(surv, np.cumsum(pmf[:, ::-1], axis=1)[:, ::-1], rtol=1e-12)
    h, r = dm.hazard(logpmf)
    np.testing.assert_allclose(h + r, 1.0, rtol=1e-12)
    np.testing.assert_allclose(h[:, -1], 1.0)
    cens = np.zeros((3, 6))
    cens[1, 2] = 1.5
    spread = dm.spread_censored(cens, logpmf)
    np.testing.assert_allclose(spread.sum(), 1.5, rtol=1e-12)
    assert np.all(spread[1, :2] == 0) and np.all(spread[[0, 2]] == 0)
    np.testing.assert_allclose(spread[1, 2:] / spread[1, 2:].sum(),
                               pmf[1, 2:] / pmf[1, 2:].sum(), rtol=1e-12)


def test_make_duration_model_names():
    assert isinstance(dm.make_duration_model("gaussian"), dm.GaussianDurations)
    assert isinstance(dm.make_duration_model("nonparametric"), dm.NonparametricDurations)
    with pytest.raises(ValueError, match="poisson"):
        dm.make_duration_model("poisson")
    with pytest.raises(ValueError, match="min_std"):
        dm.GaussianDurations(min_std=0.0)


def test_gaussian_mle_recovers_a_truncated_discretised_normal():
    # mean 3, std 4 on 1..20: the truncation at d=1 biases the moments, not the MLE
    truth = dm.gaussian_logpmf([3.0], [4.0], 20)
    counts = 50.0 * np.exp(truth)
    start = dm.gaussian_logpmf([10.0], [2.0], 20)
    mle = dm.GaussianDurations(method="mle").m_step(counts, start)
    np.testing.assert_allclose(mle, truth, atol=1e-8)
    moments = dm.GaussianDurations(method="moments").m_step(counts, start)
    assert np.abs(moments - truth).max() > 1e-2
    # the MLE step never lowers the expected log-likelihood below the previous pmf's
    for prev in (start, truth):
        new = dm.GaussianDurations().m_step(counts, prev)
        assert counts @ new[0] >= counts @ prev[0] - 1e-9
    with pytest.raises(ValueError, match="method"):
        dm.GaussianDurations(method="median")


def test_gaussian_m_step_rows_are_independent_and_never_worse():
    # the M-step fits all states at once: each row must equal the row fitted alone, and
    # never lose expected log-likelihood against the previous pmf or the moment estimate
    rng = np.random.default_rng(9)
    n_states, max_duration = 6, 60
    previous = dm.gaussian_logpmf(rng.uniform(5, 50, n_states), rng.uniform(1, 20, n_states),
                                  max_duration)
    counts = rng.gamma(0.5, 2.0, (n_states, max_duration))
    counts *= rng.random((n_states, max_duration)) < 0.4
    counts[4] = 0.0  # a state without counts keeps its pmf
    model = dm.GaussianDurations()
    together = model.m_step(counts, previous)
    moments = dm.GaussianDurations(method="moments").m_step(counts, previous)
    for k in range(n_states):
        alone = model.m_step(counts[k : k + 1], previous[k : k + 1])[0]
        np.testing.assert_allclose(np.exp(together[k]), np.exp(alone), atol=1e-12)
        gain = counts[k] @ np.where(counts[k] > 0, together[k], 0.0)
        assert gain >= counts[k] @ np.where(counts[k] > 0, previous[k], 0.0) - 1e-9
        assert gain >= counts[k] @ np.where(counts[k] > 0, moments[k], 0.0) - 1e-9
    np.testing.assert_array_equal(together[4], previous[4])
