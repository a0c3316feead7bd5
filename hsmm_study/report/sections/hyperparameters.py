"""Hyperparameters: the configured states and ``reg`` per interaction and the
model-selection scores (the ``hyperparameters`` experiment)."""

from __future__ import annotations

import pandas as pd

from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_selection_scores
from hsmm_study.report import paper
from hsmm_study.report.context import (
    Context,
    concat_results,
    config_value,
    figure_grid,
    interaction_order,
    main_runs,
)
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section


def _model_config(ctx: Context) -> tuple[dict | None, str | None]:
    for experiment in ("hyperparameters", "model_comparison", "classifier_accuracy",
                       "noise_test", "regularisation", "model_inspection"):
        for run in main_runs(ctx.runs_of(experiment))[0]:
            model = config_value(run, "model")
            if isinstance(model, dict):
                return model, experiment
    return None, None


def hyperparameters_table(ctx: Context) -> list[Block]:
    """Table: states and reg per interaction beside the paper's, and the numbers of
    states the model-selection scores pick (when a ``hyperparameters`` run exists)."""
    model, source = _model_config(ctx)
    if model is None:
        return [ctx.missing("hyperparameters", "the model hyperparameters used")]
    per = model.get("states_per_interaction") or {}
    selection = concat_results(ctx.runs_of("hyperparameters")) if ctx.runs_of("hyperparameters") \
        else None
    rows = []
    for name in interaction_order([*paper.STATES, *per]):
        row = {"interaction": name, "n_states": model.get("n_states") or per.get(name),
               "n_states_paper": paper.STATES.get(name), "reg": model.get("reg"),
               "reg_scale": model.get("reg_scale", "absolute"),
               "reg_schedule": model.get("reg_schedule", "constant"),
               "reg_paper_absolute": paper.REG}
        if selection is not None:
            for metric in ("best_n_states_bic", "best_n_states_heldout"):
                hit = selection[(selection["interaction"] == name)
                                & (selection["metric"] == metric)]["value"]
                row[metric] = float(hit.iloc[0]) if not hit.empty else None
        row.update({"model_kind": model.get("kind"), "duration_model": model.get("duration_model")})
        rows.append(row)
    frame = pd.DataFrame(rows)
    picked = ("; `best_n_states_bic` / `best_n_states_heldout`: the states with the lowest "
              "BIC / highest held-out log-likelihood" if selection is not None else "")
    scale = ("relative to each feature's training variance" if str(model.get("reg_scale"))
             == "data" else "absolute")
    return [ctx.table(frame, "hyperparameters", f"Hyperparameters per interaction (from the "
                      f"`{source}` run's config) beside the paper's; `reg` is {scale} "
                      f"(`reg_scale`), the paper's `reg_paper_absolute` is absolute "
                      f"(m² and (m/frame)²){picked}")]


def selection_scores(ctx: Context) -> list[Block]:
    """Table and figure: model-selection scores over n_states (the hyperparameters run)."""
    runs = ctx.required_runs("hyperparameters", "the model-selection scores (BIC, held-out "
                             "log-likelihood over n_states)")
    results = concat_results(runs)
    if "n_states" not in results.columns:
        return [Paragraph("**Missing:** the `hyperparameters` results have no `n_states` "
                          f"column (found {list(results.columns)}); no selection table.")]
    scores = (results.groupby(["interaction", "metric", "n_states"], sort=False)["value"]
              .mean().reset_index())
    wide = scores.pivot_table(index=["interaction", "n_states"], columns="metric",
                              values="value", sort=False).reset_index()
    wide.columns.name = None
    blocks: list[Block] = [ctx.table(wide, "model_selection", "Model-selection scores "
                                     "per interaction and number of states (BIC: lower is "
                                     "better; log-likelihoods: higher is better)")]
    metrics = list(dict.fromkeys(scores["metric"]))
    fig, axes = figure_grid(len(metrics), 1, figsize=(style.MAX_FIGURE_WIDTH,
                                                      2.9 * len(metrics) + 0.4), sharex=True)
    for ax, metric in zip(axes[:, 0], metrics, strict=True):
        plot_selection_scores(scores, metric=metric, ax=ax)
        ax.set_title(style.label(metric))
        ax.set_xlabel("")
    axes[-1, 0].set_xlabel("number of states")
    blocks.append(ctx.figure(fig, "model_selection", "Model-selection scores against the "
                             "number of states, one line per interaction: look for the "
                             "lowest BIC and the highest held-out log-likelihood of each "
                             f"interaction; the paper used {paper.STATES_TEXT} states"))
    return blocks


INTRO = (
    Paragraph("The number of states per interaction and the covariance "
              "regularisation `reg`, and the model-selection scores over the number of "
              "states that support (or question) the paper's choice of "
              f"{paper.STATES_TEXT} states and reg = {paper.REG_TEXT}."),
)

SECTION = Section("Hyperparameters", order=40, intro=INTRO, artefacts={
    "hyperparameters_table": hyperparameters_table, "model_selection": selection_scores})
