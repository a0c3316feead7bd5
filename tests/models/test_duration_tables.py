"""The compiled duration tables (pmf, survival, hazard, continuation) and the compiled
Gaussian M-step against plain numpy formulas (issue 19 moved both into numba)."""

import numpy as np
import pytest
from scipy.optimize import minimize

from hsmm_study.models import durations as dm


def _log_space_tables(logpmf):
    """The formulas of the log-space recurrence, in numpy."""
    with np.errstate(divide="ignore"):
        log_s = np.logaddexp.accumulate(logpmf[:, ::-1], axis=1)[:, ::-1]
    alive = np.isfinite(log_s)
    h = np.ones_like(logpmf)
    h[alive] = np.exp(logpmf[alive] - log_s[alive])
    log_next = np.concatenate([log_s[:, 1:], np.full((logpmf.shape[0], 1), -np.inf)], axis=1)
    r = np.zeros_like(logpmf)
    r[alive] = np.exp(log_next[alive] - log_s[alive])
    return log_s, np.minimum(h, 1.0), np.minimum(r, 1.0)


def _pmfs():
    rng = np.random.default_rng(4)
    yield dm.truncate_negligible(dm.gaussian_logpmf(rng.uniform(5, 80, 4),
                                                    rng.uniform(2, 40, 4), 300))
    yield dm.gaussian_logpmf([50.0, 5.0], [1.0, 2.0], 120)  # entries below exp(-700)
    holes = np.log(rng.dirichlet(np.ones(12), size=3))
    holes[0, [0, 4, 5, 11]] = -np.inf  # zeros inside and at both ends of the support
    holes[1, 7:] = -np.inf
    yield holes - np.logaddexp.reduce(holes, axis=1, keepdims=True)
    yield np.array([[700.5, 699.0, -np.inf, 690.0]])  # not normalised: beyond the linear range


@pytest.mark.parametrize("logpmf", list(_pmfs()))
def test_tables_equal_the_log_space_formulas(logpmf):
    log_s, h, r = _log_space_tables(logpmf)
    new_log_s = dm.log_survival(logpmf)
    np.testing.assert_array_equal(np.isfinite(new_log_s), np.isfinite(log_s))
    finite = np.isfinite(log_s)
    np.testing.assert_allclose(new_log_s[finite], log_s[finite], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(dm.survival(logpmf), np.exp(log_s), rtol=1e-13, atol=0)
    new_h, new_r = dm.hazard(logpmf)
    np.testing.assert_allclose(new_h, h, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(new_r, r, rtol=1e-13, atol=1e-300)
    cens = np.zeros_like(logpmf)
    cens[:, 1] = 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        surv = np.exp(log_s)
        ratio = np.where(surv > 0, cens / np.where(surv > 0, surv, 1.0), 0.0)
    np.testing.assert_allclose(dm.spread_censored(cens, logpmf),
                               np.exp(logpmf) * np.cumsum(ratio, axis=1), rtol=1e-12, atol=0)


def test_tables_follow_a_pmf_changed_in_place_and_hand_out_copies():
    logpmf = dm.gaussian_logpmf([6.0, 12.0], [2.0, 3.0], 30)
    h, _ = dm.hazard(logpmf)
    h[:] = -1.0  # the caller's copy
    again, _ = dm.hazard(logpmf)
    assert again.min() >= 0.0
    logpmf[0] = dm.gaussian_logpmf([20.0], [2.0], 30)[0]  # same object, new values
    moved = dm.log_survival(logpmf)
    np.testing.assert_allclose(moved, _log_space_tables(logpmf)[0], rtol=1e-13, atol=1e-13)


def _ell(counts, logpmf):
    with np.errstate(invalid="ignore"):
        return float(np.sum(np.where(counts > 0, counts * logpmf, 0.0)))


@pytest.mark.parametrize("seed", range(4))
def test_gaussian_m_step_reaches_the_optimum_of_the_full_objective(seed):
    """The compiled Newton fit (its sums skip terms below exp(-50)) against a generic
    optimiser on the full, unskipped objective over (mean, log std)."""
    rng = np.random.default_rng(seed)
    max_duration = 120
    d = np.arange(1, max_duration + 1)
    mean, std = rng.uniform(10, 90), rng.uniform(3, 20)
    counts = rng.poisson(40 * np.exp(-0.5 * ((d - mean) / std) ** 2) / std).astype(float)
    previous = dm.gaussian_logpmf([max_duration / 2], [max_duration / 4], max_duration)
    fitted = dm.GaussianDurations().m_step(counts[None], previous)[0]

    def loss(theta):
        return -_ell(counts, dm.gaussian_logpmf([theta[0]], [np.exp(theta[1])],
                                                max_duration)[0])

    start = [counts @ d / counts.sum(), np.log(std)]
    best = minimize(loss, start, method="Nelder-Mead",
                    options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
    assert _ell(counts, fitted) >= -best.fun - 1e-8
