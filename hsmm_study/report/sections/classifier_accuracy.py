"""Classifier accuracy: accuracy per observed fraction, the confusion matrices and the
regularisation ablation (the ``classifier_accuracy`` experiment)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.experiments.classifier_accuracy import (
    ACCURACY_TABLE,
    CONFUSION_FIGURE,
    CONFUSION_TABLE,
    PER_INTERACTION_FIGURE,
)
from hsmm_study.experiments.hyperparameters import FEATURE_VARIANCE_TABLE
from hsmm_study.plotting import style
from hsmm_study.report import paper
from hsmm_study.report.context import (
    Context,
    MissingTable,
    config_value,
    figure_grid,
    interaction_order,
    run_table,
)
from hsmm_study.report.document import Block, Paragraph, format_number
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section


def classifier_accuracy_table(ctx: Context) -> list[Block]:
    """Table and figure: accuracy (%) vs observed fraction, both classifiers, the paper."""
    all_runs, runs, setting = ctx.main_runs("classifier_accuracy", "the classifier accuracy")
    acc = run_table(runs, ACCURACY_TABLE)
    wide = acc.pivot_table(index=["classifier", "fraction"], columns="interaction",
                           values="mean", sort=False) * 100.0
    interactions = interaction_order([c for c in wide.columns if c != "overall"])
    wide = wide[[*interactions, "overall"]].reset_index()
    wide.columns.name = None
    wide["observed_percent"] = wide["fraction"] * 100.0
    wide["paper_overall"] = [paper.CLASSIFIER_ACCURACY.get(round(float(f), 6))
                                 if c == paper.CLASSIFIER_METHOD else None
                                 for c, f in zip(wide["classifier"], wide["fraction"],
                                                 strict=True)]
    wide = wide[["classifier", "observed_percent", *interactions, "overall",
                 "paper_overall"]]
    n_repeats = int(acc["n_repeats"].max())
    blocks: list[Block] = [ctx.table(wide, "classifier_accuracy", "Correctly "
                                     "classified test demonstrations (%) against the observed "
                                     f"part of the leader's motion, {setting}, mean over "
                                     f"{n_repeats} repeats; `paper_overall`: the "
                                     "paper's overall accuracy (majority vote, Bütepage "
                                     "data resampled to 250 steps)")]
    if {"ci_low", "ci_high", "n_demos"} <= set(acc.columns):
        ci = acc[["classifier", "fraction", "interaction", "mean", "ci_low", "ci_high",
                  "n_demos"]].copy()
        for column in ("mean", "ci_low", "ci_high"):
            ci[column] = ci[column] * 100.0
        ci.insert(1, "observed_percent", ci.pop("fraction") * 100.0)
        ci = ci.rename(columns={"mean": "accuracy"})
        blocks.append(ctx.table(ci, "classifier_accuracy_ci", "Accuracy (%) with its 95 % "
                                "Wilson interval over the distinct test demonstrations "
                                "(`n_demos`; the repeats reuse the same demonstrations, so "
                                "they do not narrow it), per classifier, observed part and "
                                "interaction"))
    fig, axes = figure_grid(figsize=(style.MAX_FIGURE_WIDTH, 4.0))
    ax = axes[0, 0]
    overall = acc[acc["interaction"] == "overall"]
    has_ci = {"ci_low", "ci_high"} <= set(acc.columns)
    for method, block in overall.groupby("classifier", sort=False):
        x, y = block["fraction"] * 100, block["mean"] * 100
        ax.plot(x, y, **{**style.series_style(method),
                         "label": f"{method} (this package)"})
        if has_ci:
            ax.fill_between(x, block["ci_low"] * 100, block["ci_high"] * 100, alpha=0.2,
                            color=style.colour(method), linewidth=0)
    fractions = sorted(paper.CLASSIFIER_ACCURACY)
    ax.plot(np.array(fractions) * 100, [paper.CLASSIFIER_ACCURACY[f] for f in fractions],
            linestyle="--", marker="s", color=style.colour("paper"),
            label="the paper (majority vote)")
    n_classes = len(interactions)
    if n_classes:
        ax.axhline(100.0 / n_classes, color="grey", linewidth=0.6, linestyle=":",
                   label=f"chance ({100.0 / n_classes:.0f} %)")
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel("correctly classified, overall (%)")
    ax.set_ylim(0, 102)
    style.legend_outside(ax)
    band = ("bands: 95 % Wilson interval over the test demonstrations" if has_ci
            else "no CI in this run (an older version)")
    blocks.append(ctx.figure(fig, "classifier_accuracy", "Overall classification accuracy "
                             f"against the observed part of the motion ({setting}; {band}) "
                             "beside the paper's (dashed): how early each classifier leaves "
                             "chance (dotted) behind"))
    for filename, name, caption in (
            (PER_INTERACTION_FIGURE, "classifier_accuracy_per_interaction",
             "Accuracy per interaction against the observed part, with 95 % Wilson bands "
             "over the test demonstrations: look for the interaction whose line stays low, "
             "that is where the errors come from"),
            (CONFUSION_FIGURE, "classifier_confusion", "Confusion matrices per classifier and "
             "observed part: rows the true interaction, columns the decision (shade: share "
             "of the row's decisions; counts in the cells). Off-diagonal counts are the "
             "confusions: look for the pair of interactions they fall on")):
        copied = ctx.copy_figure(runs[-1], filename, name, caption)
        if copied is not None:
            blocks.append(copied)
    confusion_path = runs[-1].folder / CONFUSION_TABLE
    if confusion_path.is_file():
        confusion = pd.read_csv(confusion_path)
        wide_confusion = confusion.pivot_table(
            index=["classifier", "observed_percent", "true"], columns="predicted",
            values="count", sort=False).reset_index()
        wide_confusion.columns.name = None
        blocks.append(ctx.table(wide_confusion, "classifier_confusion", "Confusion counts "
                                "(decisions over all repeats) per classifier, observed part "
                                "and true interaction (rows) against the decided interaction "
                                "(columns)"))
    blocks.extend(_classifier_ablation(ctx, all_runs))
    return blocks


def _classifier_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: overall accuracy per classifier and observed fraction, per regularisation."""
    def overall_accuracy(chosen: list[Run]) -> pd.Series:
        acc = run_table(chosen, ACCURACY_TABLE)
        overall = acc[acc["interaction"] == "overall"]
        return overall.set_index(["classifier", "fraction"])["mean"] * 100

    def shape(frame: pd.DataFrame) -> pd.DataFrame:
        frame = frame.reset_index()
        frame.insert(1, "observed_percent", frame.pop("fraction") * 100.0)
        frame["paper_overall"] = [paper.CLASSIFIER_ACCURACY.get(round(p / 100.0, 6))
                                  if c == paper.CLASSIFIER_METHOD else None
                                  for c, p in zip(frame["classifier"],
                                                  frame["observed_percent"], strict=True)]
        return frame

    return ctx.reg_ablation(runs, overall_accuracy, shape, "classifier_accuracy_regularisation",
                            "Regularisation ablation: overall accuracy (%) per classifier and "
                            "observed part, mean over repeats, per setting of the covariance "
                            "regularisation (reg = {reg}; see the model comparison's ablation for "
                            "the settings) beside the paper's")


def _variance_phrase(ctx: Context) -> str:
    """The NuiSI features' training variances as the hyperparameters run wrote them (largest
    velocity variance, range of the position variances); empty without that table."""
    runs = [run for run in ctx.runs_of("hyperparameters") if run.dataset == "nuisi"]
    try:
        table = run_table(runs[-1:], FEATURE_VARIANCE_TABLE) if runs else None
    except MissingTable:
        return ""
    if table is None or table.empty:
        return ""
    unit = "m/s" if config_value(runs[-1], "features", "velocity_units") == "per_second" \
        else "m/frame"
    velocity, position = table[table["velocity"]], table[~table["velocity"]]
    return (f" (on NuiSI at most {format_number(velocity['variance'].max(), 2)} ({unit})² per "
            f"velocity dimension, against {format_number(position['variance'].min(), 2)}-"
            f"{format_number(position['variance'].max(), 2)} m² for the positions)")


def intro(ctx: Context) -> list[Block]:
    """What the section shows, with the feature variances that explain the ablation."""
    variances = _variance_phrase(ctx)
    verb = "dwarfs" if variances else "can dwarf"
    return [Paragraph(
        "Test demonstrations classified from the first part of the leader's motion, by the "
        "majority-vote classifier (the paper's) and by the log-likelihood classifier (this "
        "package's addition). The ablation table repeats the experiment with the paper's "
        f"absolute regularisation: with it, reg = {paper.REG_TEXT} {verb} the variance of the "
        f"velocity features{variances}.")]


SECTION = Section("Classifier accuracy", order=80, intro=intro,
                  artefacts={"classifier_accuracy": classifier_accuracy_table})
