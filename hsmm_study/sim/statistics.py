"""Statistics of the simulated trials: per-placement means and which controller wins where.

``summary`` averages every trial metric over the test demonstrations per placement,
interaction and controller; ``placement_tests`` compares controller pairs across
demonstrations (paired t-test, exact Wilcoxon, Holm over placements). The Pepper-trials
experiment writes both tables (``summary.csv``, ``placement_tests.csv``); the report reads
them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.sim.config import CONTACT_INTERACTIONS as CONTACT_INTERACTIONS_ALL
from hsmm_study.sim.metrics import CONDITIONAL_METRICS, HIGHER_IS_BETTER

#: The metrics of the printed summary (``summary.csv`` has all of them).
KEY_METRICS = (
    "reach_feasibility",
    "distance_mean",
    "distance_min",
    "contact_reached",
    "contact_reached_whole_trial",
    "time_to_first_contact",
    "touch_reached",
    "touch_fraction",
    "hand_penetration_max",
    "self_penetration_max",
    "log_dimensionless_jerk",
    "sparc",
    "command_lag",
    "compute_frame_median_ms",
)
#: The metrics compared between controllers per placement (:func:`placement_tests`) and
#: drawn against the placement (the contact metrics in the human's contact phase; both
#: smoothness measures, LDLJ and SPARC, of the palm centre over the whole trial).
TEST_METRICS = (
    "distance_mean",
    "distance_min",
    "contact_reached",
    "touch_fraction",
    "hand_penetration_max",
    "log_dimensionless_jerk",
    "sparc",
    "self_penetration_max",
)
#: The controller pairs of :func:`placement_tests` (A, B): the difference is A - B.
PAIRS = (("hsmm", "hard_coded"), ("hsmm_ik", "hard_coded"), ("hsmm_ik", "hsmm"))
#: The scope of the tests pooling the contact interactions' demonstrations.
POOLED = "contact_interactions"


def _placement_keys(results: pd.DataFrame) -> list[str]:
    return [k for k in ("height_offset", "human_distance") if k in results.columns]


def summary(results: pd.DataFrame, metrics=KEY_METRICS) -> pd.DataFrame:
    """Mean over test demonstrations per placement (height offset, human distance) x
    interaction x controller (one column per metric; ``metrics=None`` keeps all), with the
    number of demonstrations ``n_demos``. A time to contact or touch is the mean over the
    trials that reached it (``contact_reached``/``touch_reached`` is the reach rate)."""
    table = results if metrics is None else results[results["metric"].isin(metrics)]
    keys = [*_placement_keys(results), "interaction", "controller"]
    wide = table.pivot_table(
        index=keys, columns="metric", values="value", aggfunc="mean", sort=False
    )
    order = [m for m in (metrics or wide.columns) if m in wide.columns]
    wide = wide[order].rename_axis(columns=None)
    counts = results.groupby(keys, sort=False)["demo"].nunique().rename("n_demos")
    return wide.join(counts).reset_index()


def _paired(a: np.ndarray, b: np.ndarray) -> dict:
    """Paired t-test and exact Wilcoxon signed-rank test of a - b (NaN where undefined)."""
    import scipy.stats  # lazily: scipy.stats is slow to import

    diff = a - b
    out = {"n": len(diff), "mean_A": float(a.mean()), "mean_B": float(b.mean()),
           "mean_diff": float(diff.mean()), "T": np.nan, "dof": len(diff) - 1,
           "p_val": np.nan, "W_val": np.nan, "p_val_wilcoxon": np.nan}
    if len(diff) < 2:
        return out
    if np.allclose(diff, 0.0, atol=1e-12):
        out.update(T=0.0, p_val=1.0, W_val=0.0, p_val_wilcoxon=1.0)
        return out
    if np.ptp(diff) > 1e-12:
        t = scipy.stats.ttest_rel(a, b)
        out.update(T=float(t.statistic), p_val=float(t.pvalue))
    nonzero = diff[np.abs(diff) > 1e-12]
    if len(nonzero) >= 1:
        w = scipy.stats.wilcoxon(nonzero, method="exact")
        out.update(W_val=float(w.statistic), p_val_wilcoxon=float(w.pvalue))
    return out


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjustment of ``p_values`` (1-d, finite), in their order: bitwise
    statsmodels' ``multipletests(p, method="holm")[1]``, without the ``gc.collect()`` that
    it runs on every call."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    adjusted = np.empty_like(p)
    adjusted[order] = np.minimum(np.maximum.accumulate(p[order] * np.arange(p.size, 0, -1)), 1)
    return adjusted


def placement_tests(results: pd.DataFrame, metrics=TEST_METRICS, pairs=PAIRS,
                    alpha: float = 0.05) -> pd.DataFrame:
    """Which controller wins where: per placement, scope (each interaction, and the contact
    interactions' demonstrations pooled, ``contact_interactions``), metric and controller
    pair (A, B), a paired t-test and an exact Wilcoxon signed-rank test of A - B across test
    demonstrations; ``p_holm`` is the t-test's p Holm-corrected over the placements of one
    scope, metric and pair. ``winner`` is the better controller (lower is better except
    for :data:`~hsmm_study.sim.metrics.HIGHER_IS_BETTER`) when the t-test's ``p_holm`` is
    below ``alpha``, else ``none``."""
    keys = _placement_keys(results)
    rows = []
    data = results[results["metric"].isin(metrics)]
    contact = data["interaction"].isin(CONTACT_INTERACTIONS_ALL)
    scopes = [(i, data["interaction"] == i) for i in dict.fromkeys(data["interaction"])]
    scopes.append((POOLED, contact))
    for scope, mask in scopes:
        part = data[mask]
        if part.empty:
            continue
        for placement, group in part.groupby(keys, sort=False):
            placement = placement if isinstance(placement, tuple) else (placement,)
            for metric, rows_m in group.groupby("metric", sort=False):
                if metric in CONDITIONAL_METRICS:
                    continue
                wide = rows_m.pivot_table(index=["interaction", "demo"], columns="controller",
                                          values="value", aggfunc="mean")
                for a, b in pairs:
                    if a not in wide or b not in wide:
                        continue
                    pair = wide[[a, b]].dropna()
                    stats = _paired(pair[a].to_numpy(), pair[b].to_numpy())
                    rows.append({**dict(zip(keys, placement, strict=True)), "scope": scope,
                                 "metric": metric, "A": a, "B": b, **stats})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    table["p_holm"] = np.nan
    for _, index in table.groupby(["scope", "metric", "A", "B"], sort=False).groups.items():
        p = table.loc[index, "p_val"]
        ok = p.notna()
        if ok.any():
            table.loc[p[ok].index, "p_holm"] = holm(p[ok].to_numpy())
    higher = table["metric"].map(lambda m: HIGHER_IS_BETTER.get(m, False))
    a_better = np.where(higher, table["mean_diff"] > 0, table["mean_diff"] < 0)
    significant = table["p_holm"] < alpha
    table["winner"] = np.where(significant, np.where(a_better, table["A"], table["B"]), "none")
    return table
