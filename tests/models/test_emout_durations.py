"""The compiled helpers of the duration M-step (durations.py) give the bits of the numpy
formulas they replaced: censored spreading, the counts' check, the supports, and the
M-step's path without fancy indexing when every state has counts."""

import numpy as np
import pytest

from hsmm_study.models import durations as dm


def _logpmf(rng, n_states, max_duration):
    logpmf = dm.gaussian_logpmf(rng.uniform(3, max_duration - 3, n_states),
                                rng.uniform(1, 6, n_states), max_duration)
    return dm.truncate_negligible(logpmf)  # exact -inf tails: zero survival there


def test_spread_censored_is_bitwise_the_numpy_formula():
    rng = np.random.default_rng(0)
    logpmf = _logpmf(rng, 5, 60)
    censored = rng.exponential(size=(5, 60)) * (rng.random((5, 60)) < 0.5)
    tables = dm._tables(logpmf)
    survival = tables.survival
    ratio = np.divide(censored, survival, out=np.zeros_like(survival), where=survival > 0)
    np.testing.assert_array_equal(dm.spread_censored(censored, logpmf),
                                  tables.pmf * np.cumsum(ratio, axis=1))
    with pytest.raises(ValueError, match=r"censored_counts must have shape \(5, 60\), found "
                                         r"\(5, 59\)"):
        dm.spread_censored(censored[:, :59], logpmf)


def test_check_counts_clips_round_off_and_names_bad_counts():
    counts = np.array([[0.0, -1e-12, 2.0], [1.0, 0.5, -0.0]])
    np.testing.assert_array_equal(dm._check_counts(counts, np.zeros((2, 3))),
                                  np.maximum(counts, 0.0))
    for bad in (np.nan, np.inf, -1e-6):
        wrong = counts.copy()
        wrong[1, 1] = bad
        with pytest.raises(ValueError, match="duration counts must be finite and non-negative"):
            dm._check_counts(wrong, np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"must have shape \(2, 4\), found \(2, 3\)"):
        dm._check_counts(counts, np.zeros((2, 4)))


def test_duration_support_is_the_first_and_last_finite_entry():
    rng = np.random.default_rng(1)
    logpmf = np.where(rng.random((20, 30)) < 0.7, -np.inf, rng.normal(size=(20, 30)))
    logpmf[:, 7] = 0.0  # every row has a finite entry
    finite = np.isfinite(logpmf)
    lo, hi = dm.duration_support(logpmf)
    np.testing.assert_array_equal(lo, finite.argmax(axis=1) + 1)
    np.testing.assert_array_equal(hi, 30 - finite[:, ::-1].argmax(axis=1))
    assert lo.dtype == hi.dtype == np.int64
    logpmf[3] = -np.inf
    with pytest.raises(ValueError, match="duration_logpmf row 3 is -inf for every duration"):
        dm.duration_support(logpmf)


def test_m_step_rows_are_the_same_with_and_without_a_state_lacking_counts():
    """The path for all states with counts (no fancy-index copies) and the path that keeps
    a state's pmf fit the other rows to the same bits."""
    rng = np.random.default_rng(2)
    previous = _logpmf(rng, 4, 80)
    counts = rng.exponential(size=(4, 80)) * np.exp(previous)
    model = dm.GaussianDurations()
    every = model.m_step(counts, previous)
    counts[1] = 0.0
    kept = model.m_step(counts, previous)
    np.testing.assert_array_equal(kept[1], previous[1])
    np.testing.assert_array_equal(kept[[0, 2, 3]], every[[0, 2, 3]])
