"""Statistics of repeated experiments that respect their design.

Every repeat of an experiment trains all approaches on the *same* random batch and tests
them on the *same* fixed test demonstrations, so

* the unit of a comparison is the per-repeat difference ``d_j = approach_j - against_j``
  (paired, same batch), and
* the repeats are not independent samples: they resample training batches from one fixed
  pool and reuse one test set. The primary test is therefore the corrected resampled t-test
  of Nadeau & Bengio (2003, "Inference for the generalization error"),
  ``t = mean(d) / sqrt((1/J + n_test/n_train) var(d))`` with ``J`` repeats and ``J - 1``
  degrees of freedom, whose variance does not shrink to zero as ``J`` grows.

Welch's unpaired two-sample t-test over repeats (the paper's protocol) is kept beside it
(``t_welch``, ``p_welch``); it treats the repeats as independent, so its ``|t|`` grows like
``sqrt(J)`` and its p-values mean nothing about new data.

Accuracy of a classifier on the test demonstrations: :func:`wilson_interval` with the number
of distinct test demonstrations as ``n`` (not the number of pooled decisions, which counts
every demonstration once per repeat).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import pandas as pd

#: The label of the primary test in the ``test`` column of every statistics table.
PRIMARY_TEST = "corrected resampled t (Nadeau-Bengio)"
#: Confidence level of every interval.
CONFIDENCE = 0.95
#: Columns of a statistics table after the keys and the group column, in order.
STAT_COLUMNS = ("n", "mean", "sd", "min", "max", "against", "mean_diff", "ci_low", "ci_high",
                "relative_diff", "better", "t", "df", "p", "significant", "test", "n_train",
                "n_test", "t_welch", "p_welch")


def _special():
    # scipy.special, not scipy.stats (0.03 s against 0.35 s of import): the same functions
    # scipy.stats.t and .norm evaluate (t.sf(x, df) = stdtr(df, -x), t.ppf(q, df) =
    # stdtrit(df, q), norm.ppf(q) = ndtri(q))
    from scipy import special

    return special


class PairedTest(NamedTuple):
    """A paired comparison: mean difference, its CI, the test statistic, df and p."""

    mean_diff: float
    ci_low: float
    ci_high: float
    t: float
    df: float
    p: float


def _undefined(mean_diff: float = math.nan) -> PairedTest:
    return PairedTest(mean_diff, math.nan, math.nan, math.nan, math.nan, math.nan)


def corrected_resampled_t(differences: Sequence[float], n_train: float, n_test: float,
                          confidence: float = CONFIDENCE) -> PairedTest:
    """Nadeau & Bengio's corrected resampled t-test of paired per-repeat ``differences``.

    ``t = mean(d) / sqrt((1/J + n_test/n_train) * var(d))`` (``var`` with ddof 1), df =
    ``J - 1``, p two-sided; the CI is ``mean(d) ± t_{df, (1+confidence)/2} * se`` with the
    same corrected ``se``. ``n_test / n_train = 0`` gives the ordinary paired t-test.

    Undefined (NaN t, p and CI; the mean difference is kept) with fewer than 2 repeats or
    when every difference is the same (e.g. every repeat trained on all training demos):
    the repeats then show no variation to test against.
    """
    d = np.asarray(differences, dtype=float)
    if d.ndim != 1:
        raise ValueError(f"differences must be 1-D (one per repeat), found shape {d.shape}")
    if not (np.isfinite(n_train) and n_train > 0 and np.isfinite(n_test) and n_test >= 0):
        raise ValueError(f"n_train must be > 0 and n_test >= 0, found n_train={n_train}, "
                         f"n_test={n_test}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), found {confidence}")
    if d.size == 0:
        return _undefined()
    mean = float(d.mean())
    if d.size < 2 or np.ptp(d) == 0:
        return _undefined(mean)
    J = d.size
    se = math.sqrt((1.0 / J + float(n_test) / float(n_train)) * float(d.var(ddof=1)))
    df = J - 1
    special = _special()
    t = mean / se
    p = float(2.0 * special.stdtr(df, -abs(t)))
    half = float(special.stdtrit(df, 0.5 + confidence / 2.0)) * se
    return PairedTest(mean, mean - half, mean + half, float(t), float(df), p)


def welch_t_test(sample: Sequence[float], other: Sequence[float]) -> tuple[float, float]:
    """Welch's unpaired two-sample t-test of ``sample`` against ``other``: (t, p
    two-sided). The paper's protocol; it ignores the pairing and the shared data.

    NaN when a sample has fewer than 2 values or both have zero variance (e.g. every repeat
    trained on all demonstrations of a small dataset): the test is then undefined.
    """
    a, b = np.asarray(sample, float), np.asarray(other, float)
    if a.size < 2 or b.size < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return float("nan"), float("nan")
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))  # Welch-Satterthwaite
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    return float(t), float(2.0 * _special().stdtr(df, -abs(t)))


def better_of(level, against, mean_diff: float, significant: bool,
              lower_is_better: bool = True) -> str:
    """``level`` or ``against`` (as text), whichever the significant difference
    ``mean_diff = level - against`` favours, or ``"none"``."""
    if not significant or not np.isfinite(mean_diff) or mean_diff == 0:
        return "none"
    level_wins = (mean_diff < 0) == lower_is_better
    return _name(level if level_wins else against)


def _name(level) -> str:
    return f"{level:g}" if isinstance(level, float) else str(level)


def _design(block: pd.DataFrame, design: Mapping | None) -> tuple[float, float]:
    """(n_train, n_test) of a block: the block's ``n_train``/``n_test`` columns (one value
    each) or ``design``; NaN when neither gives them."""
    values = []
    for column in ("n_train", "n_test"):
        if column in block.columns:
            unique = block[column].dropna().unique()
            if unique.size > 1:
                raise ValueError(f"{column} must be one value per comparison, found "
                                 f"{sorted(unique.tolist())}")
            values.append(float(unique[0]) if unique.size else math.nan)
        else:
            values.append(float(design[column]) if design and column in design else math.nan)
    return values[0], values[1]


def describe_against(results: pd.DataFrame, group: str, against, alpha: float,
                     keys: Sequence[str] = ("interaction", "metric"),
                     design: Mapping | None = None, lower_is_better: bool = True
                     ) -> pd.DataFrame:
    """Mean, SD, min, max of ``value`` per ``group`` level and ``keys``, and the paired
    comparison of every level with the level ``against``.

    Levels are paired with ``against`` by ``repeat`` (the same batch); the primary test is
    :func:`corrected_resampled_t` with the block's ``n_train``/``n_test`` columns (or
    ``design``), ``significant`` when its p < ``alpha``; ``t_welch``/``p_welch`` is
    :func:`welch_t_test` over the same values. ``relative_diff = mean_diff /
    against's mean``; ``better`` (lower values are better unless
    ``lower_is_better=False``) names the level the significant difference favours, or
    ``none``. The ``against`` level's own row has
    these columns empty.
    """
    missing = [c for c in (*keys, group, "value", "repeat") if c not in results.columns]
    if missing:
        raise ValueError(f"describe_against needs columns {missing}; found "
                         f"{list(results.columns)}")
    rows = []
    for key_values, block in results.groupby(list(keys), sort=False):
        key_values = key_values if isinstance(key_values, tuple) else (key_values,)
        base = block.loc[block[group] == against]
        base_by_repeat = base.groupby("repeat")["value"].mean()
        base_mean = float(base["value"].mean()) if len(base) else math.nan
        n_train, n_test = _design(block, design)
        for level, sub in block.groupby(group, sort=False):
            values = sub["value"].to_numpy(dtype=float)
            row = {**dict(zip(keys, key_values, strict=True)), group: level,
                   "n": values.size, "mean": values.mean(),
                   "sd": values.std(ddof=1) if values.size > 1 else 0.0,
                   "min": values.min(), "max": values.max(), "against": against}
            if level == against or base.empty:
                row.update({c: math.nan for c in ("mean_diff", "ci_low", "ci_high",
                                                  "relative_diff", "t", "df", "p", "t_welch",
                                                  "p_welch")},
                           better="", significant=False, test="")
            else:
                by_repeat = sub.groupby("repeat")["value"].mean()
                shared = by_repeat.index.intersection(base_by_repeat.index)
                d = (by_repeat.loc[shared] - base_by_repeat.loc[shared]).to_numpy()
                test = (corrected_resampled_t(d, n_train, n_test)
                        if np.isfinite(n_train) and np.isfinite(n_test) else _undefined())
                significant = bool(np.isfinite(test.p) and test.p < alpha)
                t_welch, p_welch = welch_t_test(values, base["value"].to_numpy())
                row.update(test._asdict(), significant=significant, test=PRIMARY_TEST,
                           relative_diff=(test.mean_diff / base_mean if base_mean
                                          else math.nan),
                           better=better_of(level, against, test.mean_diff, significant,
                                            lower_is_better),
                           t_welch=t_welch, p_welch=p_welch)
            row.update(n_train=n_train, n_test=n_test)
            rows.append(row)
    columns = [*keys, group, *STAT_COLUMNS]
    return pd.DataFrame(rows).loc[:, columns]


#: The label of the secondary test over test demonstrations (``test_demos`` column).
DEMO_TEST = "sign-flip permutation over test demos"
#: Up to this many test demos the sign-flip test enumerates every sign pattern exactly.
EXACT_SIGN_FLIPS = 16


def sign_flip_test(per_demo_differences: Sequence[float], n_permutations: int = 10000,
                   random_state: int | np.random.Generator = 0) -> float:
    """Two-sided p of the mean of per-demo differences under random sign flips.

    Under the null that an approach and the one it is tested against are exchangeable on every test
    demonstration, each demo's difference is as likely to have either sign. Exact (every
    one of the ``2**n`` sign patterns) for ``n <= EXACT_SIGN_FLIPS`` demos; otherwise
    ``n_permutations`` random patterns from ``random_state`` with the observed one counted,
    ``p = (1 + #{|mean*| >= |mean|}) / (1 + n_permutations)``. With ``n`` demos p is at
    least ``2 / 2**n``: 5 test demos can never reach 0.05. NaN for no demos or all
    differences zero.
    """
    d = np.asarray(per_demo_differences, dtype=float)
    if d.ndim != 1:
        raise ValueError(f"per_demo_differences must be 1-D, found shape {d.shape}")
    if d.size == 0 or not np.any(d):
        return math.nan
    observed = abs(d.mean())
    tolerance = 1e-12 * max(observed, np.abs(d).max())
    if d.size <= EXACT_SIGN_FLIPS:
        patterns = ((np.arange(2**d.size)[:, None] >> np.arange(d.size)) & 1) * 2 - 1
        means = np.abs(patterns @ d) / d.size
        return float(np.mean(means >= observed - tolerance))
    rng = np.random.default_rng(random_state)
    signs = rng.choice(np.array([-1.0, 1.0]), size=(int(n_permutations), d.size))
    means = np.abs(signs @ d) / d.size
    return float((1 + np.sum(means >= observed - tolerance)) / (1 + int(n_permutations)))


def demo_tests(demo_errors: pd.DataFrame, group: str, against,
               keys: Sequence[str] = ("interaction", "metric"), pooled: str | None = "average",
               random_state: int = 0) -> pd.DataFrame:
    """The secondary test over test demonstrations, per ``keys`` and ``group`` level.

    ``demo_errors`` holds one ``value`` per test demo (``interaction``, ``demo``), level
    and ``repeat``. Each demo's difference from ``against`` is averaged over repeats
    (pairing by repeat and demo), and :func:`sign_flip_test` tests their mean. With
    ``pooled``, the demos of every interaction together form the ``interaction=pooled``
    row. Returns ``keys, group, mean_diff_demos, p_demos, n_demos, test_demos``.
    """
    missing = [c for c in (*keys, group, "demo", "repeat", "value")
               if c not in demo_errors.columns]
    if missing:
        raise ValueError(f"demo_tests needs columns {missing}; found {list(demo_errors.columns)}")
    data = demo_errors
    if pooled is not None:
        everything = demo_errors.assign(
            demo=demo_errors["interaction"].astype(str) + "/" + demo_errors["demo"].astype(str),
            interaction=pooled)
        data = pd.concat([demo_errors, everything], ignore_index=True)
    rows = []
    for key_values, block in data.groupby(list(keys), sort=False):
        key_values = key_values if isinstance(key_values, tuple) else (key_values,)
        wide = block.pivot_table(index=["demo", "repeat"], columns=group, values="value",
                                 aggfunc="mean")
        if against not in wide.columns:
            continue
        for level in wide.columns:
            if level == against:
                continue
            per_demo = (wide[level] - wide[against]).dropna().groupby(level="demo").mean()
            rows.append({**dict(zip(keys, key_values, strict=True)), group: level,
                         "mean_diff_demos": float(per_demo.mean()),
                         "p_demos": sign_flip_test(per_demo.to_numpy(),
                                                   random_state=random_state),
                         "n_demos": int(per_demo.size), "test_demos": DEMO_TEST})
    columns = [*keys, group, "mean_diff_demos", "p_demos", "n_demos", "test_demos"]
    return pd.DataFrame(rows, columns=columns)


def average_over_interactions(results: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """Per-repeat mean over interactions, labelled ``interaction='average'``.

    ``n_train`` and ``n_test`` (when present) become the totals over the interactions of
    the repeat: the pooled training and test demonstrations behind the average.
    """
    design = [c for c in ("n_train", "n_test") if c in results.columns]
    keep = [c for c in results.columns if c not in ("interaction", "value", *design)]
    group = [c for c in keep if c in (*by, "repeat")]
    averaged = results.groupby(group, sort=False, as_index=False)["value"].mean()
    if design:
        totals = results.groupby(group, sort=False, as_index=False)[design].sum()
        averaged = averaged.merge(totals, on=group, how="left")
    for column in keep:
        if column not in averaged.columns:
            averaged[column] = results[column].iloc[0]
    averaged["interaction"] = "average"
    return averaged.loc[:, results.columns]


def compare_approaches(results: pd.DataFrame, against: str, alpha: float,
                       demo_errors: pd.DataFrame | None = None, random_state: int = 0
                       ) -> pd.DataFrame:
    """The ``statistics.csv`` of a model experiment: :func:`describe_against` of every
    ``approach`` against the approach ``against`` per interaction and metric, and over the
    per-repeat average over interactions (``interaction='average'``, with the pooled
    ``n_train``/``n_test``).

    With ``demo_errors`` (per-demo errors), the secondary test over test demonstrations
    (:func:`demo_tests`; the ``average`` row pools every interaction's demos) adds the
    columns ``mean_diff_demos, p_demos, n_demos, test_demos``."""
    averaged = average_over_interactions(results, by=("approach", "metric"))
    both = pd.concat([results, averaged], ignore_index=True)
    table = describe_against(both, group="approach", against=against, alpha=alpha)
    if demo_errors is None:
        return table
    demos = demo_tests(demo_errors, "approach", against, random_state=random_state)
    return table.merge(demos, on=["interaction", "metric", "approach"], how="left")


def headline_differences(table: pd.DataFrame, experiment: str, what: str,
                         metric: str = "mse_position") -> list[dict]:
    """Headline lines of a :func:`compare_approaches` table: per compared approach, on the
    ``average`` row of ``metric``, the mean difference from ``against``, its 95 % CI, the
    primary test's p and Welch's p."""
    rows = []
    avg = table[(table["interaction"] == "average") & (table["metric"] == metric)
                & (table["test"] == PRIMARY_TEST)]
    for r in avg.itertuples():
        name = f"{r.approach} - {r.against}: {what} difference"
        for quantity, value in ((name, r.mean_diff), (f"{name}, 95 % CI low", r.ci_low),
                                (f"{name}, 95 % CI high", r.ci_high),
                                (f"{name}: corrected resampled t p", r.p),
                                (f"{name}: Welch t p (paper's protocol)", r.p_welch)):
            rows.append({"experiment": experiment, "quantity": quantity, "value": float(value)})
    return rows


def wilson_interval(proportion, n, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a proportion observed on ``n`` independent units.

    ``proportion`` may be an average (e.g. a test demonstration's share of correct decisions
    over repeats, averaged over demonstrations); ``n`` is the number of independent units
    (distinct test demonstrations). NaN for ``n = 0``.
    """
    p = float(proportion)
    if not 0 <= p <= 1:
        raise ValueError(f"proportion must be in [0, 1], found {proportion}")
    if n < 0:
        raise ValueError(f"n must be >= 0, found {n}")
    if n == 0:
        return math.nan, math.nan
    z = float(_special().ndtri(0.5 + confidence / 2.0))
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def mean_mse_per_approach(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """Mean position MSE per approach (rows) and interaction (columns): the printed summary."""
    table = results[results["metric"] == "mse_position"]
    return table.pivot_table(index="approach", columns="interaction", values="value",
                             aggfunc="mean", sort=False).reset_index()
