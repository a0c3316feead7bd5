"""The study statistics against R: the numbers R printed, pinned as literals.

The data are written out here and, identically, in the R scripts of ``tests/study/r/``,
which print the reference values (R 4.2.2, afex 1.2.1, psych 2.2.9; Debian's
``r-base-core r-cran-afex r-cran-psych``). Rerun them from the repository root with
``Rscript tests/study/r/crafted_12x3.R`` and ``Rscript tests/study/r/ties_alpha_clustered.R``;
the tests themselves do not need R.
"""

import numpy as np
import pandas as pd
import pytest

from hsmm_study.study import statistics as S

pytestmark = pytest.mark.filterwarnings("ignore:The inplace keyword")

PARTICIPANTS = [f"P{i:02d}" for i in range(1, 13)]
CONDITIONS = ("a", "b", "c")
#: crafted_12x3.R: item "shift" rates b exactly 1 and c exactly 2 above a for everyone
BASE = np.tile([1.0, 2.0, 3.0, 4.0], 3)
VARIED = {"a": [3, 4, 2, 5, 3, 4, 5, 3, 6, 4, 5, 4], "b": [4, 4, 3, 5, 5, 3, 4, 3, 5, 4, 4, 3],
          "c": [5, 6, 4, 6, 5, 4, 4, 5, 5, 3, 4, 4]}
GROUP = ["wave"] * 5 + ["shake"] * 7
REPEAT = {"a": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1], "b": [1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1],
          "c": [1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 1, 1]}


def crafted_means() -> pd.DataFrame:
    rows = []
    for j, cond in enumerate(CONDITIONS):
        for i, pid in enumerate(PARTICIPANTS):
            common = {"participant": pid, "interaction": GROUP[i], "condition": cond}
            rows.append({**common, "item": "shift", "rating": BASE[i] + j})
            rows.append({**common, "item": "varied", "rating": float(VARIED[cond][i])})
    return pd.DataFrame(rows)


def test_rank_tests_of_a_constant_difference_are_rs():
    """R: friedman.test(shift) Q = 24, p = 6.144212353e-06; wilcox.test(a, b, paired = TRUE)
    p = 0.0006269252163 (normal approximation with continuity correction: all |d| tie)."""
    table = S.nonparametric(crafted_means(), list(CONDITIONS))
    shift = table[table["item"] == "shift"]
    friedman = shift[shift["test"] == "friedman"].iloc[0]
    assert friedman["method"] == "chisq" and friedman["note"] == ""
    assert friedman["Q"] == pytest.approx(24.0, rel=1e-12)
    assert friedman["p_unc"] == pytest.approx(6.144212353e-06, rel=1e-9)
    wilcoxon = shift[shift["test"] == "wilcoxon"]
    assert len(wilcoxon) == 3 and (wilcoxon["method"] == "asymptotic").all()
    np.testing.assert_allclose(wilcoxon["p_unc"], 0.0006269252163, rtol=1e-9)
    assert (wilcoxon["W_val"] == 0).all() and (wilcoxon["RBC"] == -1).all()
    # the ANOVA and t-test stay undefined there (zero error variance)
    assert np.isnan(S.rm_anova(crafted_means(), list(CONDITIONS)).set_index("item")
                    .at["shift", "F"])
    # the defined rows are in the Holm family: 6 Wilcoxon p-values, not 3
    holm = table.loc[table["test"] == "wilcoxon", "p_corr"]
    assert holm.notna().sum() == 6
    assert holm.iloc[0] == pytest.approx(6 * 0.0006269252163, rel=1e-9)


def test_rank_tests_are_undefined_only_without_any_difference():
    means = crafted_means()
    means = means[means["item"] == "shift"].assign(rating=lambda d: d["participant"].map(
        dict(zip(PARTICIPANTS, BASE, strict=True))))  # every condition rated alike
    table = S.nonparametric(means, list(CONDITIONS))
    assert (table["method"] == "undefined").all() and table["p_unc"].isna().all()
    assert table["note"].str.startswith("undefined").all()


def test_mcnemar_is_rs():
    """R: mcnemar.test(a, b) chi2 0, p 1 (b = c = 2: no continuity correction on a symmetric
    table); mcnemar.test(a, c) chi2 1.333333333, p 0.248213079 (b = 0, c = 3)."""
    repeat = pd.DataFrame([{"participant": pid, "trial": 1, "condition": cond,
                            "would_repeat": bool(REPEAT[cond][i])}
                           for cond in CONDITIONS for i, pid in enumerate(PARTICIPANTS)])
    table = S.would_repeat_tests(repeat, list(CONDITIONS)).set_index(["A", "B"])
    ab = table.loc[("a", "b")]
    assert (ab["yes_A_no_B"], ab["no_A_yes_B"], ab["test"]) == (2, 2, "mcnemar")
    assert (ab["chi2"], ab["p_approx"]) == (0.0, 1.0)
    assert ab["p_exact"] == 1.0
    for pair in (("a", "c"), ("b", "c")):
        row = table.loc[pair]
        assert row["chi2"] == pytest.approx(1.333333333, rel=1e-9)
        assert row["p_approx"] == pytest.approx(0.248213079, rel=1e-8)
    assert S.mcnemar(2, 2) == (0.0, 1.0)
    assert np.isnan(S.mcnemar(0, 0)[0])


@pytest.mark.parametrize(("ss_type", "condition"), [
    # afex aov_ez(..., type = 2 / 3); anova(fit, es = "pes", correction = "none" / "GG")
    # SS = F x MSE x num Df; rows: F, p (none), pes, p (GG)
    (2, (3.1666666667, 4.7096317280, 0.0210854076519, 0.32017332691, 0.02664228505)),
    (3, (4.2206349206, 6.2771482531, 0.0076597890478, 0.38564176940, 0.01076388061)),
])
def test_mixed_anova_sum_of_squares_types_are_afexs(ss_type, condition):
    means = crafted_means()
    table = S.mixed_anova(means[means["item"] == "varied"], "interaction",
                          list(CONDITIONS), ss_type=ss_type).set_index("Source")
    assert (table["ss_type"] == ss_type).all()
    ss, f, p, pes, p_gg = condition
    row = table.loc["condition"]
    assert (row["SS"], row["F"], row["p_unc"], row["np2"], row["p_GG_corr"]) == pytest.approx(
        (ss, f, p, pes, p_gg), rel=1e-8)
    assert row["eps"] == pytest.approx(1.754895679 / 2, rel=1e-8)  # afex's GG num Df / 2
    # the same in both types: the between factor and the interaction
    between, interaction = table.loc["interaction"], table.loc["Interaction"]
    assert (between["SS"], between["F"], between["p_unc"], between["np2"]) == pytest.approx(
        (0.2571428571, 0.1599526066, 0.6976096619716, 0.01574344023), rel=1e-8)
    assert (interaction["SS"], interaction["F"], interaction["p_unc"],
            interaction["p_GG_corr"]) == pytest.approx(
        (6.7761904762, 10.0779036827, 0.0009393259813, 0.00166296900), rel=1e-8)


def test_type3_equals_type2_with_equal_groups():
    means = crafted_means()
    means = means[means["item"] == "varied"].assign(
        interaction=lambda d: np.where(d["participant"] <= "P06", "wave", "shake"))
    two = S.mixed_anova(means, "interaction", ss_type=2).drop(columns="ss_type")
    three = S.mixed_anova(means, "interaction", ss_type=3).drop(columns="ss_type")
    pd.testing.assert_frame_equal(three, two, rtol=1e-10)
    with pytest.raises(ValueError, match="ss_type must be one of \\(2, 3\\).*found 1"):
        S.mixed_anova(means, "interaction", ss_type=1)


# --- ties_alpha_clustered.R ---------------------------------------------------------------
TRIALS_A = [[2, 1, 1], [2, 2, 1], [3, 3, 2], [5, 5, 4], [4, 4, 4], [2, 2, 2], [1, 1, 1],
            [5, 5, 5]]
TRIALS_B = [[1, 1, 1], [2, 1, 1], [3, 2, 2], [5, 4, 4], [3, 3, 3], [3, 3, 2], [3, 2, 2],
            [3, 3, 3]]


def test_ties_lost_to_floating_point_are_ties():
    """Four participants' means differ by 1/3, stored as four different doubles.
    R: wilcox.test(mean_a, mean_b, paired = TRUE, digits.rank = 7) p = 0.4355266647
    (ties kept: normal approximation); with R's default digits.rank = Inf the ranks see no
    tie and the exact p is 0.4609375."""
    ratings = pd.DataFrame([
        {"participant": f"P{i}", "condition": cond, "trial": t + 1, "item": "q",
         "rating": trials[i][t]}
        for cond, trials in (("a", TRIALS_A), ("b", TRIALS_B))
        for i in range(8) for t in range(3)])
    means = S.participant_means(ratings)
    wide = means.pivot(index="participant", columns="condition", values="rating")
    raw = (wide["a"] - wide["b"]).to_numpy()
    assert len(np.unique(np.abs(raw))) == 8  # the doubles: no tie without rounding
    row = S.nonparametric(means, ["a", "b"]).iloc[0]
    assert row["method"] == "asymptotic"
    assert row["p_unc"] == pytest.approx(0.4355266647, rel=1e-9)
    assert row["p_unc"] != pytest.approx(0.4609375, rel=1e-3)


def test_round_significant():
    values = S.round_significant([5 / 3 - 4 / 3, 8 / 3 - 7 / 3, 0.0, -123456789012.5, np.nan])
    assert values[0] == values[1] == 0.3333333333
    assert values[2] == 0 and values[3] == -123456789000.0 and np.isnan(values[4])


ITEMS = {"i1": [3, 4, 2, 5, 4, 3, 5, 2, 4, 3], "i2": [3, 5, 2, 4, 4, 3, 5, 3, 4, 2],
         "i3": [2, 4, 3, 5, 3, 3, 4, 2, 5, 3], "i4": [4, 4, 2, 5, 5, 2, 5, 3, 4, 3]}


def test_cronbach_alpha_and_feldt_interval_are_psychs():
    """R: psych::alpha(items)$total$raw_alpha 0.9033852236; psych::alpha.ci(...) Feldt
    95 % CI 0.7458204757, 0.9730461535 (unrounded, unlike pingouin's)."""
    means = pd.DataFrame([{"participant": f"P{i:02d}", "condition": "all", "item": item,
                           "rating": float(v)} for item, values in ITEMS.items()
                          for i, v in enumerate(values)])
    row = S.cronbach_alphas(means, {"scale": list(ITEMS)}).iloc[0]
    assert row["cronbach_alpha"] == pytest.approx(0.9033852236, rel=1e-9)
    assert (row["CI95_low"], row["CI95_high"]) == pytest.approx((0.7458204757, 0.9730461535),
                                                                rel=1e-9)
    with pytest.raises(ValueError, match="needs >= 2 participants and >= 2 items, found 1 x 4"):
        S.cronbach_alpha(np.ones((1, 4)))


YES_A = [[1, 1], [1, 0], [1, 1], [0, 0], [1, 1], [1, 1], [0, 1]]
YES_B = [[0, 0], [0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]]


def test_would_repeat_with_several_trials_is_tested_per_participant():
    """R (the formula of Durkalski et al. 2003, written out in the script): clustered
    McNemar 2.777777778, p 0.09558070455; mcnemar.test on the 14 trial pairs as if they
    were independent would give 2.285714286, p 0.1305700181."""
    repeat = pd.DataFrame([
        {"participant": f"P{i}", "condition": cond, "trial": t + 1,
         "would_repeat": bool(answers[i][t])}
        for cond, answers in (("a", YES_A), ("b", YES_B)) for i in range(7) for t in range(2)])
    row = S.would_repeat_tests(repeat, ["a", "b"]).iloc[0]
    assert (row["n_participants"], row["n_pairs"], row["test"]) == (7, 14, "clustered_mcnemar")
    assert (row["yes_A_no_B"], row["no_A_yes_B"]) == (6, 1)
    assert row["chi2"] == pytest.approx(2.777777778, rel=1e-9)
    assert row["p_approx"] == pytest.approx(0.09558070455, rel=1e-9)
    assert row["chi2"] != pytest.approx(2.285714286, rel=1e-3)
    # exact sign test over participants: 5 with more yes in a, 1 with more in b, 1 tied
    assert (row["more_yes_A"], row["more_yes_B"]) == (5, 1)
    assert row["p_exact"] == pytest.approx(2 * (1 + 6) / 64, rel=1e-12)
