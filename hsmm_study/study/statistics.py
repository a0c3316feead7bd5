"""The user-study analyses, one function per analysis, each returning a tidy DataFrame.

Inputs are the participant-level table of ``participant_means`` (one row per participant,
condition and item: the mean over that participant's trials) or the validated ratings.
Column names follow pingouin (``p_unc``, ``p_corr``, ``p_GG_corr``, ``np2``, ``ng2``,
``eps``, ``W_spher``, ``p_spher``, ``W_val``, ``RBC``). Every test that needs one row per
participant and condition checks it first (pingouin would silently average repeated rows and
drop incomplete participants; statsmodels' AnovaRM would return NaN).
"""

from __future__ import annotations

import itertools
import logging
import warnings
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import pandas as pd
import pingouin as pg
import scipy.stats

logger = logging.getLogger(__name__)

#: Largest number of pairs for which the exact Wilcoxon distribution is used.
WILCOXON_EXACT_MAX_N = 50
#: Spread (relative to the largest magnitude, at least 1) below which ratings or their
#: differences count as constant: participant means of trials carry rounding noise.
CONSTANT_RTOL = 1e-9
#: Significant digits that ratings (Friedman) and differences (Wilcoxon) are rounded to
#: before ranking, so that ties lost to floating point count as ties: a mean of three
#: trials 5/3 - 4/3 and 8/3 - 7/3 are two different doubles near 1/3 (R's ``wilcox.test``
#: has the same problem unless ``digits.rank`` is set).
RANK_DIGITS = 10
#: Sum-of-squares types the mixed ANOVA offers (``study.anova_ss_type``).
SS_TYPES = (2, 3)


def round_significant(values, digits: int = RANK_DIGITS) -> np.ndarray:
    """``values`` rounded to ``digits`` significant digits (R's ``signif``); 0, inf and NaN
    are kept."""
    values = np.array(values, dtype=float)
    finite = np.isfinite(values) & (values != 0)
    exponent = np.floor(np.log10(np.abs(values[finite])))
    scale = 10.0 ** (digits - 1 - exponent)
    values[finite] = np.round(values[finite] * scale) / scale
    return values


def _is_constant(values: np.ndarray) -> bool:
    values = np.asarray(values, float)
    scale = max(1.0, float(np.max(np.abs(values)))) if values.size else 1.0
    return values.size == 0 or float(np.ptp(values)) <= CONSTANT_RTOL * scale


#: The fewest participants a within-subject test compares (one has no error term).
MIN_PARTICIPANTS = 2


def too_few_participants(n: int) -> str:
    """``"undefined: needs at least 2 participants, found n"`` when ``n`` is too few, else
    ``""``."""
    if n < MIN_PARTICIPANTS:
        return f"undefined: needs at least {MIN_PARTICIPANTS} participants, found {n}"
    return ""


def degenerate_item(wide: pd.DataFrame) -> str:
    """Why a repeated-measures test of one item (participants x conditions) is undefined, or
    ``""``: fewer than 2 participants, every rating equal (zero variance), or every
    participant's ratings differing between conditions by the same amounts (zero variance
    of the differences: the ANOVA's error term is zero, so F would be rounding noise)."""
    values = wide.to_numpy(float)
    if too_few_participants(values.shape[0]):
        return too_few_participants(values.shape[0])
    if _is_constant(values):
        return f"undefined: every rating is {values.flat[0]:g} (zero variance)"
    residual = (values - values.mean(axis=1, keepdims=True) - values.mean(axis=0, keepdims=True)
                + values.mean())
    scale = max(1.0, float(np.max(np.abs(values))))
    if float(np.max(np.abs(residual))) <= CONSTANT_RTOL * scale:
        return ("undefined: zero variance of the differences (every participant's ratings "
                "differ between conditions by the same amounts)")
    return ""


def degenerate_pair(x: np.ndarray, y: np.ndarray) -> str:
    """Why a paired test of ``x`` against ``y`` is undefined (see ``degenerate_item``), or
    ``""``."""
    diff = np.asarray(x, float) - np.asarray(y, float)
    if too_few_participants(len(diff)):
        return too_few_participants(len(diff))
    if _is_constant(np.concatenate([np.asarray(x, float), np.asarray(y, float)])):
        return f"undefined: every rating is {float(np.asarray(x).flat[0]):g} (zero variance)"
    if _is_constant(diff):
        return (f"undefined: zero variance of the differences (every difference is "
                f"{float(diff[0]):g})")
    return ""


def _conditions(means: pd.DataFrame, conditions: Sequence[str] | None) -> list[str]:
    found = list(dict.fromkeys(means["condition"]))
    if conditions is None:
        return found
    unknown = sorted(set(found) - set(conditions))
    if unknown:
        raise ValueError(f"conditions {unknown} are in the data but not in "
                         f"conditions={list(conditions)}")
    return list(conditions)


def _items(means: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(means["item"]))


def participant_means(ratings: pd.DataFrame) -> pd.DataFrame:
    """Mean rating per participant, condition and item over that participant's trials.

    Returns ``participant, interaction, condition, item, rating, n_trials`` (``interaction``
    only when present in ``ratings``). Raises ``ValueError`` if cells differ in trial count,
    since their means would then not be comparable.
    """
    keys = [k for k in ("participant", "interaction", "condition", "item") if k in ratings]
    grouped = ratings.groupby(keys, sort=False)["rating"]
    means = grouped.mean().rename("rating").to_frame()
    means["n_trials"] = grouped.size()
    means = means.reset_index()
    counts = means["n_trials"].unique()
    if len(counts) > 1:
        worst = means.loc[means["n_trials"] != means["n_trials"].max()].head(3)
        raise ValueError(f"unbalanced trials: cells have {sorted(counts.tolist())} trials, "
                         f"e.g. {worst[keys + ['n_trials']].to_dict('records')}")
    return means


def require_balanced(means: pd.DataFrame, conditions: Sequence[str] | None = None) -> None:
    """Raise ``ValueError`` unless every participant has exactly one finite value for every
    condition of every item (what a repeated-measures test needs)."""
    conditions = _conditions(means, conditions)
    key = ["participant", "condition", "item"]
    problems = []
    duplicated = means[means.duplicated(key, keep=False)].drop_duplicates(key)
    for pid, cond, item in duplicated[key].itertuples(index=False, name=None):
        problems.append(f"participant {pid!r} has several rows for condition {cond!r}, "
                        f"item {item!r}")
    expected = pd.MultiIndex.from_product(
        [sorted(means["participant"].unique()), conditions, _items(means)], names=key)
    for pid, cond, item in expected.difference(pd.MultiIndex.from_frame(means[key])):
        problems.append(f"participant {pid!r} has no value for item {item!r}, "
                        f"condition {cond!r}")
    bad = means[~np.isfinite(means["rating"].astype(float))]
    for pid, cond, item, value in bad[key + ["rating"]].itertuples(index=False, name=None):
        problems.append(f"participant {pid!r} has a non-finite value {value!r} for item "
                        f"{item!r}, condition {cond!r}")
    if problems:
        raise ValueError("unbalanced design, a repeated-measures test needs every participant "
                         "in every condition:\n  " + "\n  ".join(problems))


def descriptives(means: pd.DataFrame, conditions: Sequence[str] | None = None) -> pd.DataFrame:
    """Per item and condition over participants: ``item, condition, n, mean, SD, median,
    IQR`` (SD with ddof=1; IQR = 75th - 25th percentile, linear interpolation)."""
    conditions = _conditions(means, conditions)
    rows = []
    for item in _items(means):
        for cond in conditions:
            values = means.loc[(means["item"] == item) & (means["condition"] == cond),
                               "rating"].to_numpy(float)
            q1, q3 = np.percentile(values, [25, 75]) if len(values) else (np.nan, np.nan)
            rows.append({"item": item, "condition": cond, "n": len(values),
                         "mean": values.mean() if len(values) else np.nan,
                         "SD": values.std(ddof=1) if len(values) > 1 else np.nan,
                         "median": np.median(values) if len(values) else np.nan,
                         "IQR": q3 - q1})
    return pd.DataFrame(rows)


_ANOVA_COLUMNS = ["item", "Source", "n", "ddof1", "ddof2", "F", "p_unc", "np2", "ng2", "eps",
                  "p_GG_corr", "sphericity", "W_spher", "p_spher", "note"]


def rm_anova(means: pd.DataFrame, conditions: Sequence[str] | None = None) -> pd.DataFrame:
    """One-way repeated-measures ANOVA over conditions, one row per item.

    Columns ``item, Source, n, ddof1, ddof2, F, p_unc, np2, ng2, eps, p_GG_corr,
    sphericity, W_spher, p_spher, note``: partial and generalised eta squared,
    Greenhouse-Geisser epsilon and corrected p, and Mauchly's W and p. With two conditions
    sphericity holds trivially: ``eps`` is 1 and the Mauchly and GG columns are NaN. An item
    with zero variance, or zero variance of the differences (``degenerate_item``), gets NaN
    statistics and a ``note`` saying why (empty for every other item).
    """
    conditions = _conditions(means, conditions)
    require_balanced(means, conditions)
    rows = []
    for item in _items(means):
        data = means[means["item"] == item]
        three = len(conditions) >= 3
        note = degenerate_item(_wide(means, item, conditions))
        if note:
            logger.warning("item %r: %s; its ANOVA is reported as undefined", item, note)
            n = data["participant"].nunique()
            k = len(conditions)
            rows.append({"item": item, "Source": "condition", "n": n, "ddof1": k - 1,
                         "ddof2": (k - 1) * (n - 1), "F": np.nan, "p_unc": np.nan,
                         "np2": np.nan, "ng2": np.nan, "eps": np.nan if three else 1.0,
                         "p_GG_corr": np.nan, "sphericity": np.nan, "W_spher": np.nan,
                         "p_spher": np.nan, "note": note})
            continue
        table = pg.rm_anova(data=data, dv="rating", within="condition",
                            subject="participant", correction=three, effsize="ng2")
        row = table.iloc[0].to_dict()
        # one-way: partial eta squared = SS_effect / (SS_effect + SS_error) = F d1 / (F d1 + d2)
        f_d1 = row["F"] * row["ddof1"]
        row.update(item=item, n=data["participant"].nunique(), np2=f_d1 / (f_d1 + row["ddof2"]),
                   note="")
        if not three:
            row.update(p_GG_corr=np.nan, sphericity=np.nan, W_spher=np.nan, p_spher=np.nan)
        rows.append(row)
    table = pd.DataFrame(rows)[_ANOVA_COLUMNS]
    return table.astype({"ddof1": int, "ddof2": int, "n": int})


def _holm(p_values: pd.Series, method: str) -> pd.Series:
    corrected = pd.Series(np.nan, index=p_values.index)
    finite = p_values.notna()
    if finite.any():
        corrected[finite] = pg.multicomp(p_values[finite].to_numpy(float), method=method)[1]
    return corrected


def _wide(means: pd.DataFrame, item: str, conditions: Sequence[str]) -> pd.DataFrame:
    data = means[means["item"] == item]
    return data.pivot(index="participant", columns="condition", values="rating")[
        list(conditions)].astype(float)


def pairwise_ttests(means: pd.DataFrame, conditions: Sequence[str] | None = None, *,
                    padjust: str = "holm") -> pd.DataFrame:
    """Paired t-tests between every pair of conditions (in the given order) for every item.

    Columns ``item, A, B, n, mean_A, mean_B, mean_diff, T, dof, alternative, p_unc, p_corr,
    p_adjust, cohen_dz, CI95_low, CI95_high, note``. Differences are A - B; ``cohen_dz`` is
    mean(A - B) / SD(A - B) (not pingouin's d_av); the t-based 95 % CI is that of the mean
    difference (unrounded; pingouin's ``CI95`` is rounded to two decimals);
    ``p_corr`` is corrected with ``padjust`` across all items and pairs together. A pair
    with zero variance of the ratings or of the differences (``degenerate_pair``) gets NaN
    ``T``, ``p_unc``, CI and ``cohen_dz`` and a ``note`` saying why.
    """
    conditions = _conditions(means, conditions)
    require_balanced(means, conditions)
    rows = []
    for item in _items(means):
        wide = _wide(means, item, conditions)
        for a, b in itertools.combinations(conditions, 2):
            x, y = wide[a].to_numpy(), wide[b].to_numpy()
            diff = x - y
            note = degenerate_pair(x, y)
            sd = 0.0 if note else diff.std(ddof=1)
            if note:
                logger.warning("item %r, %s vs %s: %s; t-test reported as undefined",
                               item, a, b, note)
                result = {"T": np.nan, "dof": len(diff) - 1, "alternative": "two-sided",
                          "p_unc": np.nan, "CI95_low": np.nan, "CI95_high": np.nan}
            else:
                test = pg.ttest(x, y, paired=True)
                half = scipy.stats.t.ppf(0.975, len(diff) - 1) * sd / np.sqrt(len(diff))
                result = {"T": float(test["T"].iloc[0]), "dof": int(test["dof"].iloc[0]),
                          "alternative": test["alternative"].iloc[0],
                          "p_unc": float(test["p_val"].iloc[0]),
                          "CI95_low": diff.mean() - half, "CI95_high": diff.mean() + half}
            rows.append({"item": item, "A": a, "B": b, "n": len(diff), "mean_A": x.mean(),
                         "mean_B": y.mean(), "mean_diff": diff.mean(), **result,
                         "cohen_dz": diff.mean() / sd if sd > 0 else np.nan, "note": note})
    table = pd.DataFrame(rows)
    table["p_corr"] = _holm(table["p_unc"], padjust)
    table["p_adjust"] = padjust
    return table[["item", "A", "B", "n", "mean_A", "mean_B", "mean_diff", "T", "dof",
                  "alternative", "p_unc", "p_corr", "p_adjust", "cohen_dz", "CI95_low",
                  "CI95_high", "note"]]


def wilcoxon_method(diff: np.ndarray) -> str:
    """``"exact"`` without zero or tied |differences| and n <= 50, else ``"asymptotic"``
    (R's ``wilcox.test`` rule); ``diff`` as ranked, i.e. after :func:`round_significant`."""
    nonzero = np.abs(diff[diff != 0])
    exact = (len(nonzero) == len(diff) and len(np.unique(nonzero)) == len(nonzero)
             and len(diff) <= WILCOXON_EXACT_MAX_N)
    return "exact" if exact else "asymptotic"


def _rank_note_pair(x: np.ndarray, y: np.ndarray, diff: np.ndarray) -> str:
    """Why the Wilcoxon test of ``x`` against ``y`` is undefined (every difference zero), or
    ``""``; a constant non-zero difference is fine for a rank test."""
    if too_few_participants(len(diff)):
        return too_few_participants(len(diff))
    if _is_constant(np.concatenate([x, y])):
        return f"undefined: every rating is {float(x.flat[0]):g} (zero variance)"
    if np.all(diff == 0):
        return "undefined: every difference is zero"
    return ""


def _rank_note_item(wide: pd.DataFrame) -> str:
    """Why the Friedman test of ``wide`` (rounded ratings) is undefined, or ``""``: only when
    every participant rates every condition alike (no within-participant ranking), or with
    fewer than 3 participants (pingouin's Friedman test needs 3)."""
    values = wide.to_numpy(float)
    if values.shape[0] < 3:
        return (f"undefined: {values.shape[0]} participant(s); the Friedman test here needs "
                "at least 3")
    if _is_constant(values):
        return f"undefined: every rating is {values.flat[0]:g} (zero variance)"
    if np.all(values == values[:, :1]):
        return ("undefined: every participant rates every condition alike (all ranks tied "
                "within each participant)")
    return ""


def nonparametric(means: pd.DataFrame, conditions: Sequence[str] | None = None, *,
                  padjust: str = "holm") -> pd.DataFrame:
    """Wilcoxon signed-rank tests for every pair and a Friedman test per item.

    Columns ``item, test, A, B, n, W_val, RBC, Q, W, ddof1, p_unc, p_corr, p_adjust,
    method, note`` (pingouin's names; NaN where a column is not the row's test). Ratings
    (Friedman) and differences (Wilcoxon) are rounded to :data:`RANK_DIGITS` significant
    digits before ranking. Wilcoxon rows (``test="wilcoxon"``): ``W_val`` the signed-rank
    statistic (the smaller rank sum), ``RBC`` the rank-biserial correlation, zero
    differences are dropped (``zero_method="wilcox"``), ``method`` is ``"exact"`` or
    ``"asymptotic"`` (normal approximation with tie and continuity correction; see
    ``wilcoxon_method``; R's ``wilcox.test`` makes the same choice), ``p_corr`` is corrected
    across items and pairs. Friedman rows (``test="friedman"``, ``A``/``B`` empty): ``Q`` the
    tie-corrected chi-square statistic with ``ddof1`` = k - 1, ``W`` Kendall's W,
    ``method="chisq"``. The rank tests are defined for a constant non-zero difference
    (every participant rates one condition exactly 1 higher: all ranks agree), unlike the
    ANOVA and t-test; they are undefined (NaN statistics, ``method="undefined"``, a
    ``note``) only when every difference is zero (Wilcoxon) or every participant rates every
    condition alike (Friedman). Undefined rows are left out of the Holm family.
    """
    conditions = _conditions(means, conditions)
    require_balanced(means, conditions)
    wilcoxon_rows, friedman_rows = [], []
    for item in _items(means):
        wide = _wide(means, item, conditions)
        for a, b in itertools.combinations(conditions, 2):
            x, y = wide[a].to_numpy(), wide[b].to_numpy()
            diff = round_significant(x - y)
            note = _rank_note_pair(x, y, diff)
            row = {"item": item, "test": "wilcoxon", "A": a, "B": b, "n": len(diff),
                   "ddof1": np.nan, "Q": np.nan, "W": np.nan, "note": note}
            if note:
                logger.warning("item %r, %s vs %s: %s; Wilcoxon reported as undefined",
                               item, a, b, note)
                row.update(W_val=np.nan, p_unc=np.nan, RBC=np.nan, method="undefined")
            else:
                method = wilcoxon_method(diff)
                test = pg.wilcoxon(diff, method=method, correction=method == "asymptotic",
                                   zero_method="wilcox")
                row.update(W_val=float(test["W_val"].iloc[0]),
                           p_unc=float(test["p_val"].iloc[0]), RBC=float(test["RBC"].iloc[0]),
                           method=method)
            wilcoxon_rows.append(row)
        rounded = wide.apply(round_significant)
        note = _rank_note_item(rounded)
        if note:
            logger.warning("item %r: %s; Friedman test reported as undefined", item, note)
            friedman_rows.append({"item": item, "test": "friedman", "A": "", "B": "",
                                  "n": wide.shape[0], "W_val": np.nan, "Q": np.nan,
                                  "ddof1": len(conditions) - 1, "p_unc": np.nan, "RBC": np.nan,
                                  "W": np.nan, "method": "undefined", "note": note})
            continue
        test = pg.friedman(data=rounded, method="chisq")
        friedman_rows.append({"item": item, "test": "friedman", "A": "", "B": "",
                              "n": wide.shape[0], "W_val": np.nan, "Q": float(test["Q"].iloc[0]),
                              "ddof1": int(test["ddof1"].iloc[0]),
                              "p_unc": float(test["p_unc"].iloc[0]), "RBC": np.nan,
                              "W": float(test["W"].iloc[0]), "method": "chisq", "note": ""})
    wilcoxon_table = pd.DataFrame(wilcoxon_rows)
    wilcoxon_table["p_corr"] = _holm(wilcoxon_table["p_unc"], padjust)
    wilcoxon_table["p_adjust"] = padjust
    friedman_table = pd.DataFrame(friedman_rows).assign(p_corr=np.nan, p_adjust="none")
    columns = ["item", "test", "A", "B", "n", "W_val", "RBC", "Q", "W", "ddof1", "p_unc",
               "p_corr", "p_adjust", "method", "note"]
    return pd.concat([wilcoxon_table[columns], friedman_table[columns]], ignore_index=True)


class WithinSums(NamedTuple):
    """Sums of squares of the within factor of a mixed design (see
    :func:`within_sums_of_squares`)."""

    type2: float
    type3: float
    error: float


def within_sums_of_squares(wide: pd.DataFrame, groups: pd.Series) -> WithinSums:
    """The within factor's Type II and Type III sums of squares and the within error's:
    ``wide`` is participants x conditions, ``groups`` each participant's between level.

    The ratings' orthonormal within contrasts Z (n x (k - 1)) are regressed on the between
    factor in sum-to-zero coding; the within effect is the intercept. Type III (car's
    ``Anova(type = 3)``, which afex calls by default) tests the unweighted mean of the group
    means of Z: SS = ``|b|^2 / ((1/G^2) sum_g 1/n_g)``. Type II (pingouin's) tests the
    weighted mean: SS = ``N |mean(Z)|^2``. The two agree when the groups are of equal size.
    The error is the residual sum of squares of Z about its group means."""
    values = wide.to_numpy(float)
    k = values.shape[1]
    # Helmert-like contrasts: orthonormal and orthogonal to the constant
    basis = np.linalg.qr(np.column_stack([np.ones(k), np.eye(k)[:, :k - 1]]))[0][:, 1:]
    scores = values @ basis
    labels = groups.loc[wide.index].to_numpy()
    levels = list(dict.fromkeys(labels))
    group_means = np.array([scores[labels == g].mean(axis=0) for g in levels])
    sizes = np.array([np.sum(labels == g) for g in levels], dtype=float)
    unweighted = group_means.mean(axis=0)
    weighted = scores.mean(axis=0)
    residual = scores - group_means[[levels.index(g) for g in labels]]
    return WithinSums(
        type2=float(len(scores) * weighted @ weighted),
        type3=float(unweighted @ unweighted / (np.sum(1.0 / sizes) / len(levels) ** 2)),
        error=float(np.sum(residual**2)),
    )


def _as_type3(table: pd.DataFrame, sums: WithinSums, between: str) -> pd.DataFrame:
    """pingouin's (Type II) mixed ANOVA table with the within factor's row recomputed from
    its Type III SS (the between and interaction rows and the error term are the same)."""
    table = table.copy()
    within = table.index[~table["Source"].isin([between, "Interaction"])][0]
    df1, df2 = table.at[within, "DF1"], table.at[within, "DF2"]
    ss = sums.type3
    f = (ss / df1) / (sums.error / df2)
    table.loc[within, ["SS", "MS", "F"]] = [ss, ss / df1, f]
    table.at[within, "p_unc"] = scipy.stats.f.sf(f, df1, df2)
    table.at[within, "np2"] = ss / (ss + sums.error)
    if "p_GG_corr" in table:
        eps = table.at[within, "eps"]
        table.at[within, "p_GG_corr"] = scipy.stats.f.sf(f, eps * df1, eps * df2)
    return table


def mixed_anova(means: pd.DataFrame, between: str = "interaction",
                conditions: Sequence[str] | None = None, *, ss_type: int = 2) -> pd.DataFrame:
    """Mixed ANOVA per item: conditions within, ``between`` (a per-participant column,
    e.g. the interaction type) between.

    Columns ``item`` plus pingouin's ``Source, SS, DF1, DF2, MS, F, p_unc, np2, eps`` (and
    ``p_GG_corr, sphericity, W_spher, p_spher`` with three or more conditions), ``ss_type``
    and ``note``; three rows per item: the between factor, the within factor and
    ``Interaction``. ``ss_type`` 2 (pingouin's, equal to afex ``type = 2``) or 3 (afex's and
    SPSS's default, see :func:`within_sums_of_squares`): they differ only in the within factor's
    row and only when the between groups differ in size. A degenerate item
    (``degenerate_item``) has NaN statistics and a ``note`` in every row (zero variance) or
    in the rows tested against the within-subject error (zero variance of the differences).
    """
    if ss_type not in SS_TYPES:
        raise ValueError(f"ss_type must be one of {SS_TYPES} (sums of squares), found "
                         f"{ss_type!r}")
    conditions = _conditions(means, conditions)
    if between not in means:
        raise ValueError(f"between factor {between!r} is not a column; found {list(means)}")
    require_balanced(means, conditions)
    if means[between].isna().any():
        lacking = sorted(means.loc[means[between].isna(), "participant"].unique())
        raise ValueError(f"participants {lacking} have no value of the between factor "
                         f"{between!r}")
    levels = means.groupby("participant")[between].nunique()
    if (levels > 1).any():
        raise ValueError(f"participants {levels[levels > 1].index.tolist()} have more than one "
                         f"value of the between factor {between!r}")
    sizes = means.drop_duplicates("participant")[between].value_counts()
    if len(sizes) < 2 or (sizes < 2).any():
        raise ValueError(f"the between factor {between!r} needs at least two levels with at "
                         f"least two participants each; found {sizes.to_dict()}")
    tables = []
    for item in _items(means):
        data = means[means["item"] == item]
        note = degenerate_item(_wide(means, item, conditions))
        with warnings.catch_warnings():
            if note:  # pingouin divides by the zero error term; the note says so instead
                warnings.simplefilter("ignore", RuntimeWarning)
            table = pg.mixed_anova(data=data, dv="rating", within="condition",
                                   subject="participant", between=between,
                                   correction=len(conditions) >= 3, effsize="np2")
        if ss_type == 3 and not note:
            groups = data.drop_duplicates("participant").set_index("participant")[between]
            sums = within_sums_of_squares(_wide(means, item, conditions), groups)
            table = _as_type3(table, sums, between)
        table["ss_type"] = ss_type
        table["note"] = ""
        if note:
            # zero variance: nothing is defined; zero variance of the differences: the
            # within-subject error is zero, so the terms tested against it are undefined
            rows = (table.index if "(zero variance)" in note
                    else table.index[table["Source"] != between])
            statistics = [c for c in ("F", "p_unc", "np2", "eps", "p_GG_corr", "W_spher",
                                      "p_spher") if c in table]
            table.loc[rows, statistics] = np.nan
            table.loc[rows, "note"] = note
            logger.warning("item %r: %s; its mixed ANOVA terms are reported as undefined",
                           item, note)
        tables.append(table.assign(item=item))
    result = pd.concat(tables, ignore_index=True)
    return result[["item"] + [c for c in result.columns if c != "item"]]


def cronbach_alpha(values: np.ndarray, confidence: float = 0.95
                   ) -> tuple[float, tuple[float, float]]:
    """Cronbach's alpha of ``values`` (participants x items) and Feldt's interval:
    ``alpha = k/(k-1) (1 - sum var_i / var_total)``; bounds ``1 - (1 - alpha) F_q(n - 1,
    (n - 1)(k - 1))`` at ``q = (1 +- confidence) / 2`` (psych's ``alpha.ci``; pingouin's is
    the same but rounded to three decimals)."""
    values = np.asarray(values, dtype=float)
    n, k = values.shape
    if n < 2 or k < 2:
        raise ValueError(f"Cronbach's alpha needs >= 2 participants and >= 2 items, found "
                         f"{n} x {k}")
    alpha = k / (k - 1) * (1 - values.var(axis=0, ddof=1).sum()
                           / values.sum(axis=1).var(ddof=1))
    df1, df2 = n - 1, (n - 1) * (k - 1)
    low = 1 - (1 - alpha) * scipy.stats.f.ppf((1 + confidence) / 2, df1, df2)
    high = 1 - (1 - alpha) * scipy.stats.f.ppf((1 - confidence) / 2, df1, df2)
    return float(alpha), (float(low), float(high))


def cronbach_alphas(means: pd.DataFrame, scales: Mapping[str, Sequence[str]],
                    conditions: Sequence[str] | None = None) -> pd.DataFrame:
    """Cronbach's alpha of each configured scale (a group of items), per condition, over
    participants' trial means. Columns ``scale, condition, n_items, n, cronbach_alpha,
    CI95_low, CI95_high`` (Feldt's 95 % CI, unrounded; :func:`cronbach_alpha`) and
    ``note``: alpha is undefined (empty) when the scale's total has zero variance, and an
    item with zero variance (a ceiling item) is named, since it lowers alpha without
    measuring anything."""
    conditions = _conditions(means, conditions)
    known = set(_items(means))
    rows = []
    for scale, items in scales.items():
        items = list(items)
        unknown = [i for i in items if i not in known]
        if unknown or len(items) < 2:
            raise ValueError(f"scale {scale!r} needs two or more known items; found {items} "
                             f"(unknown: {unknown}; known items: {sorted(known)})")
        for cond in conditions:
            data = means[(means["condition"] == cond) & means["item"].isin(items)]
            wide = data.pivot(index="participant", columns="item", values="rating")[items]
            if wide.isna().any().any():
                raise ValueError(f"scale {scale!r}, condition {cond!r}: participants "
                                 f"{wide.index[wide.isna().any(axis=1)].tolist()} lack items")
            values = wide.astype(float)
            constant = [i for i in items if _is_constant(values[i].to_numpy())]
            if _is_constant(values.sum(axis=1).to_numpy()):
                alpha, ci = np.nan, (np.nan, np.nan)
                note = "undefined: the scale's total has zero variance"
            else:
                alpha, ci = cronbach_alpha(values.to_numpy())
                note = (f"items {constant} have zero variance (every rating equal)"
                        if constant else "")
            rows.append({"scale": scale, "condition": cond, "n_items": len(items),
                         "n": len(wide), "cronbach_alpha": float(alpha),
                         "CI95_low": float(ci[0]), "CI95_high": float(ci[1]), "note": note})
    return pd.DataFrame(rows, columns=["scale", "condition", "n_items", "n", "cronbach_alpha",
                                       "CI95_low", "CI95_high", "note"])


def would_repeat_counts(repeat: pd.DataFrame,
                        conditions: Sequence[str] | None = None) -> pd.DataFrame:
    """Yes/no counts per condition: ``condition, n, n_yes, n_no, proportion_yes``."""
    conditions = _conditions(repeat, conditions)
    rows = []
    for cond in conditions:
        answers = repeat.loc[repeat["condition"] == cond, "would_repeat"].astype(bool)
        rows.append({"condition": cond, "n": len(answers), "n_yes": int(answers.sum()),
                     "n_no": int((~answers).sum()),
                     "proportion_yes": answers.mean() if len(answers) else np.nan})
    return pd.DataFrame(rows)


def mcnemar(yes_no: int, no_yes: int) -> tuple[float, float]:
    """McNemar's chi-square (1 dof) and its p-value for the discordant counts, as R's
    ``mcnemar.test`` (``correct = TRUE``) computes them: ``(|b - c| - 1)^2 / (b + c)`` when
    b != c, else ``(b - c)^2 / (b + c)`` = 0 (R corrects only when the table is not
    symmetric; pingouin always subtracts 1 and reports 0.25 for b = c = 2). NaN for b + c = 0."""
    if yes_no < 0 or no_yes < 0:
        raise ValueError(f"discordant counts must be >= 0, found {yes_no} and {no_yes}")
    if yes_no + no_yes == 0:
        return np.nan, np.nan
    diff = abs(yes_no - no_yes)
    chi2 = (diff - 1 if diff else 0) ** 2 / (yes_no + no_yes)
    return float(chi2), float(scipy.stats.chi2.sf(chi2, 1))


def clustered_mcnemar(net: np.ndarray) -> tuple[float, float]:
    """Durkalski et al. (2003) McNemar statistic for matched pairs clustered in participants:
    ``(sum_k d_k)^2 / sum_k d_k^2`` with ``d_k = b_k - c_k`` participant k's discordant
    counts (yes-no minus no-yes), chi-square with 1 dof; NaN when every d_k is 0. With one
    pair per participant it is McNemar's statistic without continuity correction."""
    net = np.asarray(net, dtype=float)
    denominator = float(np.sum(net**2))
    if denominator == 0:
        return np.nan, np.nan
    chi2 = float(np.sum(net)) ** 2 / denominator
    return chi2, float(scipy.stats.chi2.sf(chi2, 1))


_REPEAT_TEST_COLUMNS = ["A", "B", "n_participants", "n_pairs", "both_yes", "yes_A_no_B",
                        "no_A_yes_B", "both_no", "more_yes_A", "more_yes_B", "test", "chi2",
                        "dof", "p_approx", "p_exact"]


def would_repeat_tests(repeat: pd.DataFrame,
                       conditions: Sequence[str] | None = None) -> pd.DataFrame:
    """Would-repeat answers of two conditions compared per participant, for each pair.

    Answers are paired by participant and trial; the counts ``both_yes, yes_A_no_B,
    no_A_yes_B, both_no`` are over those ``n_pairs``. A participant's trials are not
    independent, so the tests treat participants as the units: ``more_yes_A`` /
    ``more_yes_B`` count the participants with more yes in A than in B (and the reverse),
    ``p_exact`` is the exact sign test on them (participants without a difference dropped).
    With one trial per participant (``test="mcnemar"``) ``chi2``/``p_approx`` are R's
    ``mcnemar.test`` (:func:`mcnemar`) and ``p_exact`` is the exact McNemar (binomial) test;
    with several (``test="clustered_mcnemar"``) they are Durkalski's clustered McNemar
    (:func:`clustered_mcnemar`). Without any difference chi2 and p_approx are NaN and
    p_exact 1.
    """
    conditions = _conditions(repeat, conditions)
    wide = repeat.pivot(index=["participant", "trial"], columns="condition",
                        values="would_repeat")
    if wide[conditions].isna().any().any():
        raise ValueError("unbalanced would-repeat answers: (participant, trial) pairs "
                         f"{wide.index[wide[conditions].isna().any(axis=1)].tolist()} lack a "
                         "condition")
    participant = wide.index.get_level_values("participant")
    one_trial = not participant.duplicated().any()
    rows = []
    for a, b in itertools.combinations(conditions, 2):
        x, y = wide[a].astype(bool).to_numpy(), wide[b].astype(bool).to_numpy()
        yes_no, no_yes = x & ~y, ~x & y
        net = (pd.Series(yes_no.astype(int) - no_yes.astype(int), index=participant)
               .groupby(level=0, sort=False).sum().to_numpy())
        more_a, more_b = int(np.sum(net > 0)), int(np.sum(net < 0))
        if one_trial:
            chi2, p_approx = mcnemar(int(yes_no.sum()), int(no_yes.sum()))
        else:
            chi2, p_approx = clustered_mcnemar(net)
        p_exact = (scipy.stats.binomtest(more_a, more_a + more_b, 0.5).pvalue
                   if more_a + more_b else 1.0)
        rows.append({"A": a, "B": b, "n_participants": len(net), "n_pairs": len(x),
                     "both_yes": int(np.sum(x & y)), "yes_A_no_B": int(yes_no.sum()),
                     "no_A_yes_B": int(no_yes.sum()), "both_no": int(np.sum(~x & ~y)),
                     "more_yes_A": more_a, "more_yes_B": more_b,
                     "test": "mcnemar" if one_trial else "clustered_mcnemar", "chi2": chi2,
                     "dof": 1, "p_approx": p_approx, "p_exact": float(p_exact)})
    return pd.DataFrame(rows, columns=_REPEAT_TEST_COLUMNS)


def demographics(participants: pd.DataFrame) -> pd.DataFrame:
    """Pre-questionnaire summary, one row per numeric variable or categorical level.

    Columns ``variable, level, n, mean, SD, min, max, count, percent, summary``: numeric
    columns fill ``n`` (non-missing answers), ``mean``, ``SD`` (ddof=1), ``min``, ``max``;
    categorical columns give one row per level with its ``count`` and ``percent`` of
    non-missing answers. ``summary`` is the text of a paper's table, as the reference
    reports it: ``"24.29 ± 2.76"`` (mean ± SD, two decimals) or ``"3 female"`` (count, level).
    """
    rows = []
    for column in participants.columns.drop("participant", errors="ignore"):
        values = participants[column].dropna()
        if pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values):
            values = values.astype(float)
            sd = values.std(ddof=1) if len(values) > 1 else np.nan
            rows.append({"variable": column, "level": "", "n": len(values),
                         "mean": values.mean(), "SD": sd, "min": values.min(),
                         "max": values.max(), "summary": f"{values.mean():.2f} ± {sd:.2f}"})
        else:
            counts = values.astype(str).value_counts().sort_index()
            for level, count in counts.items():
                rows.append({"variable": column, "level": level, "n": len(values),
                             "count": int(count), "percent": 100.0 * count / len(values),
                             "summary": f"{int(count)} {level}"})
    return pd.DataFrame(rows, columns=["variable", "level", "n", "mean", "SD", "min", "max",
                                       "count", "percent", "summary"])
