"""Statistics that respect the experiments' design: paired, corrected for resampling."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from hsmm_study.experiments import classifier_accuracy
from hsmm_study.experiments import statistics as stats


def test_corrected_resampled_t_by_hand():
    d = [1.0, 2.0, 3.0, 4.0, 6.0]
    # by hand: mean 3.2, var (ddof 1) = 14.8 / 4 = 3.7, factor 1/5 + 5/15 = 8/15,
    # se = sqrt(8/15 * 3.7) = 1.4047538, t = 3.2 / 1.4047538 = 2.277979, df = 4
    result = stats.corrected_resampled_t(d, n_train=15, n_test=5)
    se = math.sqrt(8 / 15 * 3.7)
    assert result.mean_diff == pytest.approx(3.2, rel=1e-12)
    assert result.t == pytest.approx(2.277979, rel=1e-6)
    assert result.df == 4
    # p and the CI's quantile from scipy's t distribution (the second implementation)
    assert result.p == pytest.approx(2 * scipy_stats.t.sf(3.2 / se, 4), rel=1e-12)
    half = scipy_stats.t.ppf(0.975, 4) * se
    assert (result.ci_low, result.ci_high) == pytest.approx((3.2 - half, 3.2 + half), rel=1e-12)
    assert result.ci_low < 3.2 < result.ci_high


def test_without_correction_it_is_scipy_paired_t():
    rng = np.random.default_rng(1)
    a, b = rng.normal(1.0, 1.0, 12), rng.normal(0.5, 1.0, 12)
    result = stats.corrected_resampled_t(a - b, n_train=10, n_test=0)
    expected = scipy_stats.ttest_rel(a, b)
    assert (result.t, result.p) == pytest.approx((expected.statistic, expected.pvalue),
                                                 rel=1e-10)


def test_undefined_cases_and_bad_design():
    assert math.isnan(stats.corrected_resampled_t([1.0], 10, 2).p)
    constant = stats.corrected_resampled_t([0.5, 0.5, 0.5], 10, 2)
    assert constant.mean_diff == 0.5 and math.isnan(constant.t) and math.isnan(constant.ci_low)
    with pytest.raises(ValueError, match="n_train must be > 0"):
        stats.corrected_resampled_t([1.0, 2.0], n_train=0, n_test=2)


def test_corrected_t_stays_bounded_as_repeats_grow_while_welch_grows():
    """The DONE criterion in closed form: repeats that resample the same per-repeat
    differences (same mean and SD at every J) give a corrected |t| bounded by
    mean / (sd sqrt(n_test / n_train)), while the uncorrected and Welch |t| grow ~ sqrt(J)."""
    pattern = np.array([0.8, 1.2, 1.0, 0.6, 1.4])
    baseline = np.array([5.0, 5.5, 4.5, 5.2, 4.8])
    n_train, n_test = 15, 5
    t_corrected, t_welch = {}, {}
    for repeats in (5, 40):
        d = np.tile(pattern, repeats // pattern.size)
        base = np.tile(baseline, repeats // baseline.size)
        t_corrected[repeats] = stats.corrected_resampled_t(d, n_train, n_test).t
        t_welch[repeats] = stats.welch_t_test(base + d, base)[0]
    bound = pattern.mean() / (pattern.std(ddof=0) * math.sqrt(n_test / n_train))  # J -> inf
    assert abs(t_corrected[40]) < bound
    assert abs(t_corrected[40]) / abs(t_corrected[5]) <= 1.6
    assert abs(t_welch[40]) / abs(t_welch[5]) > 2.5  # sqrt(8) = 2.8 up to the ddof


def test_paired_detects_a_shift_that_welch_misses_in_noisy_repeats():
    rng = np.random.default_rng(4)
    base = rng.normal(10.0, 3.0, 20)  # repeats differ a lot (batch to batch)
    alt = base + 0.5 + rng.normal(0.0, 0.2, 20)  # but the approach is always 0.5 worse
    rows = [{"interaction": "x", "metric": "mse", "approach": model, "value": value, "repeat": r,
             "n_train": 15, "n_test": 1}
            for model, values in (("ref", base), ("alt", alt)) for r, value in enumerate(values)]
    table = stats.describe_against(pd.DataFrame(rows), "approach", "ref", alpha=0.05)
    alt_row = table.set_index("approach").loc["alt"]
    assert alt_row["p"] < 0.001 and alt_row["significant"]
    assert alt_row["p_welch"] > 0.3
    assert alt_row["better"] == "ref"  # alt's error is higher: the baseline is better
    d = alt - base
    assert alt_row["mean_diff"] == pytest.approx(d.mean(), rel=1e-12)
    assert alt_row["relative_diff"] == pytest.approx(d.mean() / base.mean(), rel=1e-12)
    assert alt_row["test"] == stats.PRIMARY_TEST
    assert (alt_row["n_train"], alt_row["n_test"]) == (15, 1)
    ref_row = table.set_index("approach").loc["ref"]
    assert ref_row["better"] == "" and np.isnan(ref_row["p"]) and np.isnan(ref_row["t_welch"])


def test_pairing_is_by_repeat_not_by_row_order():
    rows = [{"interaction": "x", "metric": "m", "approach": m, "value": v, "repeat": r,
             "n_train": 4, "n_test": 1}
            for m, pairs in {"ref": [(0, 1.0), (1, 5.0), (2, 3.0)],
                             "alt": [(2, 2.0), (0, 0.0), (1, 4.5)]}.items()
            for r, v in pairs]
    table = stats.describe_against(pd.DataFrame(rows), "approach", "ref", alpha=0.05)
    expected = stats.corrected_resampled_t([-1.0, -0.5, -1.0], 4, 1)
    assert table.set_index("approach").loc["alt", "t"] == pytest.approx(expected.t, rel=1e-12)


def test_better_follows_the_sign_and_the_direction():
    assert stats.better_of("hmm", "hsmm", -1.0, True) == "hmm"
    assert stats.better_of("hmm", "hsmm", 1.0, True) == "hsmm"
    assert stats.better_of("hmm", "hsmm", 1.0, False) == "none"
    assert stats.better_of("hmm", "hsmm", 1.0, True, lower_is_better=False) == "hmm"
    assert stats.better_of(1e-3, 1e-2, -1.0, True) == "0.001"


def test_average_row_pools_the_design():
    rows = pd.DataFrame({"interaction": ["a", "b", "a", "b"], "approach": "m", "metric": "mse",
                         "value": [1.0, 3.0, 5.0, 9.0], "repeat": [0, 0, 1, 1],
                         "n_train": [15, 10, 15, 10], "n_test": [5, 3, 5, 3]})
    averaged = stats.average_over_interactions(rows, by=("approach", "metric"))
    assert averaged["value"].tolist() == [2.0, 7.0]
    assert averaged["n_train"].tolist() == [25, 25] and averaged["n_test"].tolist() == [8, 8]


def test_corrected_ci_covers_at_the_nominal_rate_on_independent_repeats():
    """With no shared data (n_test = 0) the CI is the paired t CI: ~95 % coverage."""
    rng = np.random.default_rng(7)
    covered = [stats.corrected_resampled_t(rng.normal(0.3, 1.0, 8), 10, 0) for _ in range(2000)]
    coverage = np.mean([r.ci_low <= 0.3 <= r.ci_high for r in covered])
    assert 0.93 <= coverage <= 0.97


def test_wilson_interval_against_the_formula_and_its_coverage():
    # 9 of 11 by the closed form (Wilson 1927), z = 1.959964
    z, n, p = 1.959964, 11, 9 / 11
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    assert stats.wilson_interval(p, n) == pytest.approx((centre - half, centre + half),
                                                        rel=1e-6)
    low, high = stats.wilson_interval(1.0, 11)
    assert high == 1.0 and 0.7 < low < 0.75  # a perfect score on 11 demos is not certainty
    rng = np.random.default_rng(2)
    hits = rng.binomial(11, 0.7, size=4000)
    coverage = np.mean([lo <= 0.7 <= hi
                        for lo, hi in (stats.wilson_interval(k / 11, 11) for k in hits)])
    assert 0.90 <= coverage <= 0.99
    with pytest.raises(ValueError, match="proportion must be in"):
        stats.wilson_interval(1.2, 5)


def _accuracy_rows(correct_by_repeat, n_test):
    rows = []
    for repeat, n_correct in enumerate(correct_by_repeat):
        for metric, value in (("n_correct", n_correct), ("n_test", n_test),
                              ("accuracy", n_correct / n_test)):
            rows.append({"interaction": "overall", "model_kind": "hsmm", "metric": metric,
                         "value": float(value), "classifier": "c", "fraction": 0.5,
                         "repeat": repeat})
    return pd.DataFrame(rows)


def test_accuracy_ci_counts_distinct_demos_not_pooled_decisions():
    few = classifier_accuracy.accuracy_table(_accuracy_rows([8, 9, 10], 11)).iloc[0]
    many = classifier_accuracy.accuracy_table(_accuracy_rows([8, 9, 10] * 30, 11)).iloc[0]
    assert few["n_demos"] == many["n_demos"] == 11
    assert few["mean"] == pytest.approx(9 / 11)
    # the same demos classified 30 times as often: the CI over demos does not shrink
    assert (many["ci_low"], many["ci_high"]) == pytest.approx((few["ci_low"], few["ci_high"]))
    assert (few["ci_low"], few["ci_high"]) == pytest.approx(stats.wilson_interval(9 / 11, 11))


def test_confusion_counts_sum_to_the_decisions():
    decisions = pd.DataFrame({
        "classifier": "c", "fraction": [0.5] * 6 + [1.0] * 6, "repeat": [0, 0, 0, 1, 1, 1] * 2,
        "truth": ["a", "a", "b"] * 4, "demo": [0, 1, 0] * 4,
        "predicted": ["a", "b", "b", "a", "a", "b", "a", "a", "a", "a", "a", "b"]})
    table = classifier_accuracy.confusion_table(decisions, ["a", "b", "c"])
    assert set(table.columns) == {"classifier", "observed_percent", "true", "predicted",
                                  "count", "fraction"}
    per_point = table.groupby("observed_percent")["count"].sum()
    assert per_point.to_dict() == {50.0: 6, 100.0: 6}
    half = table[table["observed_percent"] == 50.0].set_index(["true", "predicted"])
    assert half.loc[("a", "a"), "count"] == 3 and half.loc[("a", "b"), "count"] == 1
    assert half.loc[("a", "a"), "fraction"] == pytest.approx(0.75)
    assert half.loc[("b", "b"), "fraction"] == 1.0 and half.loc[("b", "a"), "count"] == 0
    assert np.isnan(half.loc[("c", "c"), "fraction"])  # no test demo of c
    with pytest.raises(ValueError, match=r"\['a'\]"):
        classifier_accuracy.confusion_table(decisions, ["b"])


def test_sign_flip_test_exact_by_enumeration_and_its_floor():
    # 3 demos, differences 1, 2, 3: of the 8 sign patterns only +++ and --- reach |mean| 2
    assert stats.sign_flip_test([1.0, 2.0, 3.0]) == pytest.approx(2 / 8)
    # differences 1, -1, 3 (sum 3): the sums of the 8 patterns are +-3, +-5, +-1, +-3, so
    # 6 of 8 reach |sum| >= 3
    assert stats.sign_flip_test([1.0, -1.0, 3.0]) == pytest.approx(6 / 8)
    assert stats.sign_flip_test([0.5] * 5) == pytest.approx(2 / 32)  # 5 demos: never < 0.05
    assert np.isnan(stats.sign_flip_test([0.0, 0.0]))


def test_sign_flip_test_random_flips_match_the_exact_p():
    d = np.random.default_rng(5).normal(0.4, 1.0, 16)
    exact = stats.sign_flip_test(d)  # 16 demos: enumerated
    original = stats.EXACT_SIGN_FLIPS
    try:
        stats.EXACT_SIGN_FLIPS = 10
        sampled = stats.sign_flip_test(d, n_permutations=20000, random_state=1)
    finally:
        stats.EXACT_SIGN_FLIPS = original
    assert sampled == pytest.approx(exact, abs=0.01)


def test_demo_tests_average_over_repeats_per_demo_and_pool_interactions():
    rows = []
    for interaction, shift in (("a", 1.0), ("b", 2.0)):
        for demo in range(3):
            for repeat in range(2):
                base = 10.0 + demo + repeat
                rows.append({"interaction": interaction, "metric": "m", "approach": "ref",
                             "demo": demo, "repeat": repeat, "value": base})
                rows.append({"interaction": interaction, "metric": "m", "approach": "alt",
                             "demo": demo, "repeat": repeat,
                             "value": base + shift * (demo + 1) + repeat})
    table = stats.demo_tests(pd.DataFrame(rows), "approach", "ref").set_index("interaction")
    # per demo, averaged over repeats: a: 1.5, 2.5, 3.5; b: 2.5, 4.5, 6.5
    assert table.loc["a", "mean_diff_demos"] == pytest.approx(2.5)
    assert table.loc["a", "p_demos"] == pytest.approx(stats.sign_flip_test([1.5, 2.5, 3.5]))
    assert table.loc["average", "n_demos"] == 6
    assert table.loc["average", "p_demos"] == pytest.approx(
        stats.sign_flip_test([1.5, 2.5, 3.5, 2.5, 4.5, 6.5]))
    assert set(table["test_demos"]) == {stats.DEMO_TEST}


@pytest.mark.filterwarnings("ignore:Precision loss:RuntimeWarning")  # scipy, constant sample
def test_tests_and_intervals_equal_scipy_stats_without_importing_it(monkeypatch):
    """The statistics evaluate scipy.special (0.03 s of import, not scipy.stats' 0.35 s of
    every experiment's start-up); their values are scipy.stats' to rounding."""
    import sys

    import scipy

    rng = np.random.default_rng(7)
    samples = [(rng.normal(1.0, 1.0, 12), rng.normal(0.4, 2.0, 7)),
               (rng.normal(0.0, 0.1, 40), np.full(5, 0.02)),  # one constant sample
               (rng.normal(3.0, 1.0, 3), rng.normal(3.0, 1.0, 3))]
    expected = [scipy_stats.ttest_ind(a, b, equal_var=False) for a, b in samples]
    d = rng.normal(0.3, 1.0, 9)
    se = math.sqrt((1 / 9 + 4 / 12) * d.var(ddof=1))
    quantiles = {c: (scipy_stats.t.ppf(0.5 + c / 2, 8), scipy_stats.norm.ppf(0.5 + c / 2))
                 for c in (0.9, 0.95, 0.99)}
    monkeypatch.delattr(scipy, "stats")
    monkeypatch.setitem(sys.modules, "scipy.stats", None)  # importing it now fails
    for (a, b), ref in zip(samples, expected, strict=True):
        assert stats.welch_t_test(a, b) == pytest.approx((ref.statistic, ref.pvalue),
                                                         rel=1e-12)
    for confidence, (t_quantile, z) in quantiles.items():
        result = stats.corrected_resampled_t(d, n_train=12, n_test=4, confidence=confidence)
        assert result.ci_high - result.mean_diff == pytest.approx(t_quantile * se, rel=1e-12)
        centre = (0.6 + z**2 / 22) / (1 + z**2 / 11)
        half = z / (1 + z**2 / 11) * math.sqrt(0.6 * 0.4 / 11 + z**2 / (4 * 11**2))
        assert stats.wilson_interval(0.6, 11, confidence) == pytest.approx(
            (centre - half, centre + half), rel=1e-12)
