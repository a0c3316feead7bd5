"""Sentences built from statistics tables: the report's key results, never written by hand.

Every function here takes a table an experiment wrote (its ``statistics.csv``, the
classifier's accuracy with CIs, the hyperparameter search's scores, the Pepper placement
tests) and returns sentences that state the direction, the effect with its 95 % CI, the
test and its p, for reversals as plainly as for wins. Nothing here computes a statistic;
it only reads and words the tables' columns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from hsmm_study.report.document import format_number

#: Columns a paired statistics table must have (experiments/statistics.py writes them).
PAIRED_COLUMNS = ("interaction", "approach", "mean", "against", "mean_diff", "ci_low", "ci_high",
                  "relative_diff", "better", "t", "df", "p", "significant", "test")


class MissingColumns(LookupError):
    """A statistics table lacks the columns of the paired tests (a run of an older version)."""


def require_columns(table: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    """Raise :class:`MissingColumns` naming the columns of ``columns`` that ``table`` lacks."""
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise MissingColumns(f"{what} has no column(s) {', '.join(missing)} (a run of an "
                             "older version; rerun it to write them)")


def _num(value, digits: int = 3) -> str:
    return format_number(value, digits)


def _p(value) -> str:
    p = float(value)
    if not math.isfinite(p):
        return "p undefined"
    return f"p = {format_number(p, 2)}"


def _percent(fraction) -> str:
    value = 100.0 * float(fraction)
    return f"{'+' if value > 0 else '−' if value < 0 else '±'}{abs(value):.1f} %"


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def interaction_label(name: str) -> str:
    return "the average over interactions" if name == "average" else name.replace("_", " ")


def comparison_evidence(row: pd.Series, unit: str = "") -> str:
    """One paired row as evidence: both means named by their approach, the difference
    (relative and absolute, with its 95 % CI), the test with df and p."""
    against_mean = float(row["mean"]) - float(row["mean_diff"])
    approach, against = str(row["approach"]), str(row["against"])
    u = _unit(unit)
    text = (f"`{approach}` {_num(row['mean'], 4)} vs `{against}` {_num(against_mean, 4)}{u} "
            f"({approach} − {against}: {_percent(row['relative_diff'])}, "
            f"{_num(row['mean_diff'])}{u}, 95 % CI [{_num(row['ci_low'])}, "
            f"{_num(row['ci_high'])}]; {row['test']}: t({_num(row['df'])}) = "
            f"{_num(row['t'])}, {_p(row['p'])}")
    if "p_demos" in row and pd.notna(row.get("p_demos")):
        text += f"; over test demonstrations {_p(row['p_demos'])}"
    return text + ")"


def comparison_sentence(row: pd.Series, quantity: str, unit: str = "") -> str:
    """One approach against the one it is tested against on one interaction (or the
    average), in words."""
    approach, against = f"`{row['approach']}`", f"`{row['against']}`"
    where = interaction_label(str(row["interaction"]))
    evidence = comparison_evidence(row, unit)
    if not bool(row["significant"]):
        return (f"On {where}, {approach} and {against} do not differ significantly in "
                f"{quantity}: {evidence}.")
    better = str(row["better"])
    worse = against if better == str(row["approach"]) else approach
    return (f"On {where}, `{better}` has the lower {quantity} (better than {worse}): "
            f"{evidence}.")


#: The ``verdict`` of a table row that is the reference itself, and of one that does not
#: differ significantly from it.
REFERENCE_VERDICT = "reference"
NO_DIFFERENCE_VERDICT = "no significant difference"


def verdict(row: pd.Series) -> str:
    """One paired row's result in words, with its direction and effect size: ``"−12 %
    better"`` / ``"+30 % worse"`` (relative to ``against``, :func:`direction_label`),
    :data:`NO_DIFFERENCE_VERDICT`, or :data:`REFERENCE_VERDICT` for ``against`` itself."""
    from hsmm_study.plotting.experiments import direction_label

    if str(row["approach"]) == str(row["against"]):
        return REFERENCE_VERDICT
    text = direction_label(str(row["approach"]), str(row["better"]), row["relative_diff"],
                           bool(row["significant"]))
    return text or NO_DIFFERENCE_VERDICT


def with_verdict(stats: pd.DataFrame) -> pd.DataFrame:
    """``stats`` (a paired statistics table) with a ``verdict`` column (:func:`verdict`)."""
    require_columns(stats, ("approach", "against", "better", "relative_diff", "significant"),
                    "the statistics table")
    out = stats.copy()
    out["verdict"] = [verdict(row) for _, row in stats.iterrows()] if len(stats) else []
    return out


def paired_claims(stats: pd.DataFrame, quantity: str, unit: str = "",
                  metric: str = "mse_position") -> list[str]:
    """Key-result sentences of one statistics table: per compared approach, the average over
    interactions, then every interaction whose significant result goes the other way than
    the average's (a reversal) or is significant where the average is not."""
    require_columns(stats, PAIRED_COLUMNS, "the statistics table")
    part = stats[stats["metric"] == metric] if "metric" in stats.columns else stats
    part = part[part["approach"] != part["against"]]
    sentences = []
    for _approach, rows in part.groupby("approach", sort=False):
        average = rows[rows["interaction"] == "average"]
        per = rows[rows["interaction"] != "average"]
        if average.empty:
            sentences.extend(comparison_sentence(r, quantity, unit) for _, r in per.iterrows())
            continue
        avg = average.iloc[0]
        sentences.append(comparison_sentence(avg, quantity, unit))
        avg_winner = str(avg["better"]) if bool(avg["significant"]) else "none"
        for _, row in per.iterrows():
            if bool(row["significant"]) and str(row["better"]) != avg_winner:
                lead = "Reversal: " if avg_winner != "none" else ""
                sentences.append(lead + comparison_sentence(row, quantity, unit))
    return sentences


def accuracy_claims(accuracy: pd.DataFrame, fractions: Sequence[float],
                    paper: dict[float, float] | None = None,
                    paper_classifier: str = "") -> list[str]:
    """Overall accuracy with its 95 % CI per classifier at each observed fraction given
    (``accuracy``: classifier, fraction, interaction, mean, ci_low, ci_high in 0-1)."""
    require_columns(accuracy, ("classifier", "fraction", "interaction", "mean", "ci_low",
                               "ci_high"), "the classifier accuracy table")
    overall = accuracy[accuracy["interaction"] == "overall"]
    sentences = []
    for fraction in fractions:
        rows = overall[(overall["fraction"] - fraction).abs() < 1e-9]
        if rows.empty:
            continue
        parts = [f"`{r['classifier']}` {100 * r['mean']:.1f} % (95 % CI "
                 f"{100 * r['ci_low']:.1f}-{100 * r['ci_high']:.1f} %)"
                 for _, r in rows.iterrows()]
        sentence = (f"With {100 * fraction:.0f} % of the leader's motion observed, the "
                    f"classifiers are correct on {' and '.join(parts)} of the test "
                    "demonstrations")
        paper_value = (paper or {}).get(round(float(fraction), 6))
        if paper_value is not None:
            sentence += f"; the paper reports {paper_value:g} % ({paper_classifier})"
        sentences.append(sentence + ".")
    return sentences


def selection_edge_claims(scores: pd.DataFrame) -> list[str]:
    """Where a model-selection score is best at the edge of the tested grid of states
    (``scores``: interaction, n_states, metric, value; BIC lower, log-likelihoods higher
    is better), say so: the optimum may lie beyond the grid."""
    sentences = []
    scores = scores.dropna(subset=["n_states"])
    grid = sorted({int(k) for k in scores["n_states"]})
    if len(grid) < 2:
        return sentences
    for metric, lower_is_better in (("bic", True), ("heldout_log_likelihood", False)):
        block = scores[scores["metric"] == metric]
        if block.empty:
            continue
        mean = block.groupby(["interaction", "n_states"], sort=False)["value"].mean()
        at_top, at_bottom, interior = [], [], []
        for interaction, per in mean.groupby(level=0, sort=False):
            per = per.droplevel(0)
            best = int(per.idxmin() if lower_is_better else per.idxmax())
            (at_top if best == grid[-1] else at_bottom if best == grid[0]
             else interior).append(f"{interaction_label(interaction)} ({best})")
        name = "BIC" if metric == "bic" else "the held-out log-likelihood"
        text = f"Over {grid[0]}-{grid[-1]} states, {name} is best"
        parts = []
        if interior:
            parts.append(f"inside the grid for {', '.join(interior)}")
        if at_top:
            parts.append(f"at the largest tested number for {', '.join(at_top)}, so its "
                         "optimum may lie beyond the grid")
        if at_bottom:
            parts.append(f"at the smallest tested number for {', '.join(at_bottom)}")
        sentences.append(f"{text} {'; '.join(parts)}.")
    return sentences


#: ``winner`` values of a placement test without a significant winner.
NO_WINNER = ("none", "nan", "")


def placement_claims(tests: pd.DataFrame, placement: dict, metrics: Sequence[str],
                     labels: dict[str, str] | None = None) -> list[str]:
    """The Pepper placement tests at one placement: for every metric and controller pair,
    the winner (Holm-corrected), both means and the mean difference, or no difference."""
    require_columns(tests, ("metric", "A", "B", "n", "mean_A", "mean_B", "mean_diff", "p_holm",
                            "winner"), "the Pepper placement tests")
    block = tests
    for key, value in placement.items():
        block = block[(block[key] - value).abs() < 1e-9]
    sentences = []
    for metric in metrics:
        rows = block[block["metric"] == metric]
        if rows.empty:
            continue
        label = (labels or {}).get(metric, metric)
        wins, ties = [], []
        for _, r in rows.iterrows():
            pair = f"`{r['A']}` {_num(r['mean_A'])} vs `{r['B']}` {_num(r['mean_B'])}"
            evidence = (f"{pair} (difference {_num(r['mean_diff'])}, n = {int(r['n'])} demos, "
                        f"Holm {_p(r['p_holm'])})")
            winner = str(r["winner"])
            if winner in NO_WINNER:
                ties.append(evidence)
            else:
                wins.append(f"`{winner}` wins: {evidence}")
        text = f"{label}: " + ("; ".join(wins) if wins else "no pair differs")
        if wins and ties:
            text += "; no significant difference for " + "; ".join(ties)
        elif ties and not wins:
            text += " (" + "; ".join(ties) + ")"
        sentences.append(text + ".")
    return sentences


def placement_win_claims(tests: pd.DataFrame, feasibility: pd.DataFrame, metrics: Sequence[str],
                         threshold: float = 0.5,
                         labels: dict[str, str] | None = None) -> list[str]:
    """Per metric and controller pair, at how many reachable placements (``feasibility``:
    the pooled ``reach_feasibility`` per placement, >= ``threshold``) and at how many others
    each controller wins (Holm p < 0.05)."""
    keys = ["height_offset", "human_distance"]
    merged = tests.merge(feasibility[[*keys, "reach_feasibility"]], on=keys, how="left")
    merged["reachable"] = merged["reach_feasibility"] >= threshold
    sentences = []
    for metric in metrics:
        rows = merged[merged["metric"] == metric]
        if rows.empty:
            continue
        parts = []
        for (a, b), pair in rows.groupby(["A", "B"], sort=False):
            counts = []
            for reachable, label in ((True, "reachable"), (False, "unreachable")):
                block = pair[pair["reachable"] == reachable]
                if block.empty:
                    continue
                wins = block["winner"].astype(str)
                counts.append(f"{label} {int((wins == a).sum())} / {int((wins == b).sum())} / "
                              f"{int((~wins.isin([a, b])).sum())} of {len(block)}")
            parts.append(f"`{a}` / `{b}` / neither wins at " + ", ".join(counts))
        name = (labels or {}).get(metric, metric)
        sentences.append(f"{name}, placements with at least {100 * threshold:.0f} % of the "
                         f"contact-phase frames reachable (reachable) and the others: "
                         + "; ".join(parts) + ".")
    return sentences
