"""The analyses against pingouin's published examples, statsmodels and textbook identities."""

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
import scipy.stats
from statsmodels.stats.anova import AnovaRM

from hsmm_study.study import statistics as S
from hsmm_study.study.simulate import simulate_study
from hsmm_study.study.validation import validate_study

# pingouin 0.7 itself calls DataFrame.dropna(inplace=True), deprecated in pandas 3.1
pytestmark = pytest.mark.filterwarnings("ignore:The inplace keyword:DeprecationWarning",
                                        "ignore:The inplace keyword")


def study_means(n=12, conditions=("hsmm", "hard_coded"), seed=0, **kwargs):
    sim = simulate_study(n, conditions=conditions, random_state=seed, **kwargs)
    study = validate_study(sim.ratings, sim.repeat, sim.participants)
    return study, S.participant_means(study.ratings)


def wide_to_means(wide: pd.DataFrame, item="score") -> pd.DataFrame:
    long = wide.reset_index(names="participant").melt(
        id_vars="participant", var_name="condition", value_name="rating")
    return long.assign(item=item)


# --- pingouin's published examples (values from the docstrings of pingouin 0.7.0) ---------

def test_rm_anova_wide_published_values():
    wide = pg.read_dataset("rm_anova_wide")
    # pingouin drops incomplete subjects silently; we refuse, so drop them explicitly
    with pytest.raises(ValueError, match="unbalanced design"):
        S.rm_anova(wide_to_means(wide).dropna())
    table = S.rm_anova(wide_to_means(wide.dropna()))
    row = table.iloc[0]
    assert (row["ddof1"], row["ddof2"]) == (3, 24)
    assert row["F"] == pytest.approx(5.200652, abs=1e-6)
    assert row["p_unc"] == pytest.approx(0.006557, abs=1e-6)
    assert row["ng2"] == pytest.approx(0.346392, abs=1e-6)
    assert row["eps"] == pytest.approx(0.694329, abs=1e-6)
    assert np.isfinite(row["W_spher"]) and 0 < row["p_spher"] < 1
    assert row["p_unc"] < row["p_GG_corr"] < 1
    # partial eta squared from the F statistic
    assert row["np2"] == pytest.approx(row["F"] * 3 / (row["F"] * 3 + 24), rel=1e-10)


def test_mixed_anova_published_values():
    data = pg.read_dataset("mixed_anova").rename(
        columns={"Subject": "participant", "Time": "condition", "Scores": "rating"})
    table = S.mixed_anova(data.assign(item="scores"), between="Group")
    table = table.set_index("Source")
    published = {"Group": (5.052, 0.028, 0.080), "condition": (4.027, 0.020, 0.065),
                 "Interaction": (2.728, 0.070, 0.045)}
    for source, (f, p, np2) in published.items():
        assert table.at[source, "F"] == pytest.approx(f, abs=5e-4)
        assert table.at[source, "p_unc"] == pytest.approx(p, abs=5e-4)
        assert table.at[source, "np2"] == pytest.approx(np2, abs=5e-4)
    assert table.at["condition", "eps"] == pytest.approx(0.998, abs=5e-4)


def test_cronbach_alpha_published_values():
    data = pg.read_dataset("cronbach_alpha").rename(
        columns={"Subj": "participant", "Items": "item", "Scores": "rating"})
    items = list(dict.fromkeys(data["item"]))
    table = S.cronbach_alphas(data.assign(condition="all"), {"questionnaire": items})
    assert table.at[0, "cronbach_alpha"] == pytest.approx(0.5917188485995826, abs=1e-12)
    # pingouin publishes the interval rounded to three decimals; ours is unrounded
    assert (table.at[0, "CI95_low"], table.at[0, "CI95_high"]) == pytest.approx(
        (0.195, 0.84), abs=5e-4)
    assert table.at[0, "CI95_low"] != 0.195
    assert table.at[0, "n_items"] == len(items)


def test_mcnemar_published_values():
    data = pg.read_dataset("chi2_mcnemar")
    repeat = pd.concat([
        pd.DataFrame({"participant": data["subject"], "trial": 1, "condition": cond,
                      "would_repeat": data[column].astype(bool)})
        for cond, column in (("X", "treatment_X"), ("Y", "treatment_Y"))])
    row = S.would_repeat_tests(repeat, ["X", "Y"]).iloc[0]
    assert (row["yes_A_no_B"], row["no_A_yes_B"]) == (8, 40)
    assert row["chi2"] == pytest.approx(20.020833, abs=1e-6)
    assert row["p_approx"] == pytest.approx(0.000008, abs=5e-7)
    assert row["p_exact"] == pytest.approx(0.000003, abs=5e-7)


# --- cross-checks and identities ----------------------------------------------------------

def test_rm_anova_agrees_with_statsmodels():
    _, means = study_means(10, conditions=("a", "b", "c"), seed=3, effects={"b": 0.6})
    table = S.rm_anova(means).set_index("item")
    for item, data in means.groupby("item"):
        reference = AnovaRM(data, "rating", "participant", within=["condition"]).fit()
        ref = reference.anova_table.iloc[0]
        assert table.at[item, "F"] == pytest.approx(ref["F Value"], rel=1e-8, abs=1e-8)
        assert table.at[item, "p_unc"] == pytest.approx(ref["Pr > F"], rel=1e-8, abs=1e-8)
        assert (table.at[item, "ddof1"], table.at[item, "ddof2"]) == (ref["Num DF"],
                                                                      ref["Den DF"])
        assert 0.5 <= table.at[item, "eps"] <= 1.0
        np2 = pg.rm_anova(data=data, dv="rating", within="condition", subject="participant",
                          effsize="np2").at[0, "np2"]
        assert table.at[item, "np2"] == pytest.approx(np2, rel=1e-10)


def test_f_equals_t_squared_for_two_conditions():
    _, means = study_means(12, seed=4, effects={"hsmm": 0.4})
    anova = S.rm_anova(means).set_index("item")
    pairwise = S.pairwise_ttests(means).set_index("item")
    assert np.allclose(anova["F"], pairwise.loc[anova.index, "T"] ** 2, rtol=1e-10)
    assert np.allclose(anova["p_unc"], pairwise.loc[anova.index, "p_unc"], rtol=1e-10)
    assert anova["eps"].eq(1.0).all() and anova["p_GG_corr"].isna().all()


def test_pairwise_effect_size_ci_and_holm():
    _, means = study_means(12, conditions=("a", "b", "c"), seed=5, effects={"a": 0.8})
    table = S.pairwise_ttests(means)
    assert len(table) == 7 * 3
    assert list(table[["A", "B"]].drop_duplicates().itertuples(index=False, name=None)) == [
        ("a", "b"), ("a", "c"), ("b", "c")]  # the given order, not alphabetical by accident
    first = table.iloc[0]
    wide = means[means["item"] == first["item"]].pivot(
        index="participant", columns="condition", values="rating")
    diff = (wide["a"] - wide["b"]).to_numpy()
    assert first["cohen_dz"] == pytest.approx(diff.mean() / diff.std(ddof=1), rel=1e-12)
    assert first["mean_diff"] == pytest.approx(diff.mean())
    low, high = scipy.stats.t.interval(0.95, len(diff) - 1, loc=diff.mean(),
                                       scale=scipy.stats.sem(diff))
    assert (first["CI95_low"], first["CI95_high"]) == pytest.approx((low, high), rel=1e-10)
    expected = pg.multicomp(table["p_unc"].to_numpy(), method="holm")[1]
    assert np.allclose(table["p_corr"], expected)
    assert (table["p_corr"] >= table["p_unc"]).all()


def test_friedman_with_two_participants_is_undefined_not_an_error():
    _, means = study_means(2, conditions=("a", "b", "c"), seed=6, effects={"c": 0.7})
    table = S.nonparametric(means)
    friedman = table[table["test"] == "friedman"]
    assert not friedman.empty and (friedman["method"] == "undefined").all()
    assert friedman["note"].str.contains("2 participant").all()
    assert friedman["p_unc"].isna().all()


def test_nonparametric_against_scipy():
    _, means = study_means(12, conditions=("a", "b", "c"), seed=6, effects={"c": 0.7})
    table = S.nonparametric(means)
    wil = table[table["test"] == "wilcoxon"]
    fri = table[table["test"] == "friedman"].set_index("item")
    assert len(wil) == 21 and len(fri) == 7
    for row in wil.itertuples():
        wide = means[means["item"] == row.item].pivot(
            index="participant", columns="condition", values="rating")
        diff = (wide[row.A] - wide[row.B]).to_numpy()
        assert row.method == S.wilcoxon_method(diff)
        ref = scipy.stats.wilcoxon(wide[row.A], wide[row.B], method=row.method,
                                   correction=row.method == "asymptotic",
                                   zero_method="wilcox")
        assert row.p_unc == pytest.approx(ref.pvalue, rel=1e-10)
        assert row.W_val == pytest.approx(ref.statistic, rel=1e-12)
    for item in fri.index:
        wide = means[means["item"] == item].pivot(
            index="participant", columns="condition", values="rating")
        ref = scipy.stats.friedmanchisquare(*(wide[c] for c in ("a", "b", "c")))
        assert fri.at[item, "Q"] == pytest.approx(ref.statistic, rel=1e-10)
        assert fri.at[item, "p_unc"] == pytest.approx(ref.pvalue, rel=1e-10)
        assert fri.at[item, "method"] == "chisq"
    # the statistics keep pingouin's own column names
    data = means[means["item"] == fri.index[0]]
    published = pg.friedman(data=data, dv="rating", within="condition", subject="participant")
    assert {"Q", "W", "ddof1", "p_unc"} <= set(published.columns) & set(table.columns)
    assert {"W_val", "RBC"} <= set(pg.wilcoxon(np.arange(5.0), np.ones(5)).columns)
    assert wil[["Q", "W"]].isna().all().all() and fri["W_val"].isna().all()


def test_wilcoxon_method_choice():
    assert S.wilcoxon_method(np.array([1.0, -2.0, 3.0, 4.5])) == "exact"
    assert S.wilcoxon_method(np.array([1.0, -1.0, 3.0])) == "asymptotic"   # tie in |d|
    assert S.wilcoxon_method(np.array([0.0, 2.0, 3.0])) == "asymptotic"    # a zero
    assert S.wilcoxon_method(np.arange(1.0, 60.0)) == "asymptotic"         # n > 50


def test_repeated_rows_are_refused_not_averaged():
    _, means = study_means(6, seed=1)
    doubled = pd.concat([means, means.iloc[[0]]], ignore_index=True)
    for analysis in (S.rm_anova, S.pairwise_ttests, S.nonparametric):
        with pytest.raises(ValueError, match="several rows"):
            analysis(doubled)
    with pytest.raises(ValueError, match="no value for item"):
        S.rm_anova(means.iloc[1:])


def test_unbalanced_trials_are_refused():
    study, _ = study_means(4, seed=2)
    with pytest.raises(ValueError, match="unbalanced trials"):
        S.participant_means(study.ratings.iloc[1:])


def test_participant_means_average_the_trials():
    study, means = study_means(5, seed=8)
    first = means.iloc[0]
    rows = study.ratings[(study.ratings["participant"] == first["participant"])
                         & (study.ratings["condition"] == first["condition"])
                         & (study.ratings["item"] == first["item"])]
    assert first["rating"] == pytest.approx(rows["rating"].mean())
    assert first["n_trials"] == len(rows) == 2


def test_descriptives():
    _, means = study_means(9, seed=9)
    table = S.descriptives(means)
    assert len(table) == 14 and (table["n"] == 9).all()
    row = table.iloc[3]
    values = means[(means["item"] == row["item"]) & (means["condition"] == row["condition"])]
    values = values["rating"].to_numpy()
    assert row["mean"] == pytest.approx(values.mean())
    assert row["SD"] == pytest.approx(values.std(ddof=1))
    assert row["median"] == pytest.approx(np.median(values))
    assert row["IQR"] == pytest.approx(scipy.stats.iqr(values))


def test_mixed_anova_needs_two_groups():
    _, means = study_means(6, seed=10, interactions=("handshake",))
    with pytest.raises(ValueError, match="at least two levels"):
        S.mixed_anova(means)
    with pytest.raises(ValueError, match="between factor 'group' is not a column"):
        S.mixed_anova(means, between="group")


def test_cronbach_names_a_ceiling_item_and_is_undefined_on_a_constant_scale():
    _, means = study_means(8, seed=11)
    items = sorted(means["item"].unique())[:3]
    ceiling = means.copy()
    ceiling.loc[ceiling["item"] == items[0], "rating"] = 5.0
    table = S.cronbach_alphas(ceiling, {"scale": items})
    assert table["cronbach_alpha"].notna().all()
    assert table["note"].str.contains(rf"items \['{items[0]}'\] have zero variance").all()
    flat = means.copy()
    flat.loc[flat["item"].isin(items), "rating"] = 4.0
    table = S.cronbach_alphas(flat, {"scale": items})
    assert table["cronbach_alpha"].isna().all() and table["CI95_low"].isna().all()
    assert (table["note"] == "undefined: the scale's total has zero variance").all()
    normal = S.cronbach_alphas(means, {"scale": items})
    assert (normal["note"] == "").all()


def test_cronbach_rejects_unknown_items():
    _, means = study_means(6, seed=11)
    with pytest.raises(ValueError, match="scale 'social' needs two or more known items"):
        S.cronbach_alphas(means, {"social": ["fun", "nonsense"]})


def test_would_repeat_counts_and_no_discordant_pairs():
    repeat = pd.DataFrame({"participant": ["P1", "P1", "P2", "P2"], "trial": 1,
                           "condition": ["a", "b", "a", "b"],
                           "would_repeat": [True, True, False, False]})
    counts = S.would_repeat_counts(repeat)
    assert counts["n_yes"].tolist() == [1, 1] and counts["n"].tolist() == [2, 2]
    row = S.would_repeat_tests(repeat).iloc[0]
    assert np.isnan(row["chi2"]) and row["p_exact"] == 1.0


def test_demographics():
    participants = pd.DataFrame({"participant": ["a", "b", "c", "d"],
                                 "age": [20.0, 22.0, np.nan, 30.0],
                                 "gender": ["female", "male", "male", "male"]})
    table = S.demographics(participants)
    age = table[table["variable"] == "age"].iloc[0]
    assert age["n"] == 3
    assert age["mean"] == pytest.approx(24.0) and age["SD"] == pytest.approx(np.std(
        [20, 22, 30], ddof=1))
    gender = table[table["variable"] == "gender"].set_index("level")
    assert gender.at["male", "count"] == 3 and gender.at["female", "percent"] == 25.0


def test_demographics_summary_reads_like_the_reference():
    rng = np.random.default_rng(3)
    ages = rng.integers(20, 30, size=14).astype(float)
    participants = pd.DataFrame({"participant": [f"P{k:02d}" for k in range(14)],
                                 "age": ages, "gender": ["female"] * 3 + ["male"] * 11})
    table = S.demographics(participants)
    age = table[table["variable"] == "age"].iloc[0]
    assert age["summary"] == f"{ages.mean():.2f} ± {ages.std(ddof=1):.2f}"
    gender = table[table["variable"] == "gender"].set_index("level")["summary"]
    assert gender.to_dict() == {"female": "3 female", "male": "11 male"}


# --- degenerate items (issue 12): undefined with a note, consistently in every table -------

def _with_degenerate_items(means: pd.DataFrame) -> pd.DataFrame:
    """``means`` plus a ceiling item (every rating 5) and an item whose conditions differ by
    exactly one point for every participant."""
    first = means[means["item"] == means["item"].iloc[0]]
    ceiling = first.assign(item="ceiling", rating=5.0)
    shift = first.assign(item="shift")
    base = np.linspace(1.0, 3.0, shift["participant"].nunique())
    offset = {c: float(i) for i, c in enumerate(dict.fromkeys(shift["condition"]))}
    codes = shift["participant"].astype("category").cat.codes.to_numpy()
    shift["rating"] = base[codes] + shift["condition"].map(offset).to_numpy()
    return pd.concat([means, ceiling, shift], ignore_index=True)


@pytest.mark.slow
@pytest.mark.parametrize("conditions", [("hsmm", "hard_coded"), ("hsmm", "hard_coded", "ik")])
def test_degenerate_items_are_undefined_in_every_table(conditions):
    _, means = study_means(conditions=conditions)
    items = list(dict.fromkeys(means["item"]))
    full = _with_degenerate_items(means)
    anova = S.rm_anova(full, list(conditions)).set_index("item")
    pairwise = S.pairwise_ttests(full, list(conditions))
    nonpar = S.nonparametric(full, list(conditions))
    for item, why in (("ceiling", "zero variance"), ("shift", "zero variance of the differences")):
        assert np.isnan(anova.at[item, "F"]) and np.isnan(anova.at[item, "p_unc"])
        assert why in anova.at[item, "note"]
        rows = pairwise[pairwise["item"] == item]
        assert rows["T"].isna().all() and rows["p_unc"].isna().all()
        assert rows["note"].str.contains(why).all()
        rows = nonpar[nonpar["item"] == item]
        if item == "ceiling":
            assert rows["p_unc"].isna().all() and (rows["method"] == "undefined").all()
            assert rows["note"].str.contains("undefined").all()
        else:  # the rank tests are defined for a constant non-zero difference
            assert rows["p_unc"].notna().all() and (rows["note"] == "").all()
            assert (rows.loc[rows["test"] == "wilcoxon", "RBC"].abs() == 1).all()
    # every other item is unaffected (same numbers as without the degenerate items)
    alone = S.rm_anova(means, list(conditions)).set_index("item")
    pd.testing.assert_frame_equal(anova.loc[items], alone, check_dtype=False)
    assert (anova.loc[items, "note"] == "").all()
    alone_pairs = S.pairwise_ttests(means, list(conditions))
    kept = pairwise[pairwise["item"].isin(items)].reset_index(drop=True)
    np.testing.assert_allclose(kept["p_unc"], alone_pairs["p_unc"], rtol=1e-12)


def test_constant_difference_does_not_report_rounding_noise_as_f():
    """Conditions differing by exactly one point: no F of 1e16 beside an undefined t."""
    wide = pd.DataFrame({"a": [1 / 3 + i for i in range(8)],
                         "b": [4 / 3 + i for i in range(8)]})
    means = wide_to_means(wide)
    anova = S.rm_anova(means, ["a", "b"])
    assert np.isnan(anova.loc[0, "F"]) and "differences" in anova.loc[0, "note"]
    pairwise = S.pairwise_ttests(means, ["a", "b"])
    assert np.isnan(pairwise.loc[0, "T"])
    assert "zero variance of the differences" in pairwise.loc[0, "note"]


@pytest.mark.slow
def test_ceiling_item_leaves_the_study_analysis_writing_every_table(tmp_path):
    from hsmm_study.study.pipeline import analyse

    sim = simulate_study(10, conditions=("hsmm", "hard_coded"), random_state=1)
    ratings = sim.ratings.copy()
    item = ratings["item"].iloc[0]
    ratings.loc[ratings["item"] == item, "rating"] = ratings["rating"].max()
    study = validate_study(ratings, sim.repeat, sim.participants)
    results = analyse(study, tmp_path)
    anova = pd.read_csv(tmp_path / "anova.csv").set_index("item")
    assert np.isnan(anova.at[item, "F"]) and "zero variance" in anova.at[item, "note"]
    assert (tmp_path / "nonparametric.csv").is_file() and (tmp_path / "pairwise.csv").is_file()
    assert results.anova["note"].fillna("").str.len().gt(0).sum() == 1


def test_mixed_anova_marks_degenerate_items_with_a_note():
    _, means = study_means(n=12, seed=3)
    means = means.assign(interaction=np.where(
        means["participant"].astype("category").cat.codes % 2 == 0, "wave", "shake"))
    full = _with_degenerate_items(means)
    table = S.mixed_anova(full, "interaction")
    ceiling = table[table["item"] == "ceiling"]
    assert ceiling["F"].isna().all() and ceiling["note"].str.contains("zero variance").all()
    shift = table[table["item"] == "shift"].set_index("Source")
    assert np.isnan(shift.at["condition", "F"]) and np.isnan(shift.at["Interaction", "F"])
    assert "differences" in shift.at["condition", "note"] and shift.at["interaction", "note"] == ""
    others = table[~table["item"].isin(["ceiling", "shift"])]
    assert (others["note"] == "").all() and others["F"].notna().all()
