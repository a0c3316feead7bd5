"""Trained models: states, transitions and durations of one model per interaction (the
``model_inspection`` experiment)."""

from __future__ import annotations

import numpy as np

from hsmm_study.experiments.model_inspection import FIGURE
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_transition_matrix
from hsmm_study.report import paper
from hsmm_study.report.context import Context, config_value, figure_grid, interaction_order
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section


def model_inspection_figures(ctx: Context) -> list[Block]:
    """Figures and tables: a trained model per inspected interaction (handshake, rocket)."""
    runs = ctx.required_runs("model_inspection", "the trained-model inspection")
    blocks: list[Block] = []
    for run in sorted(runs, key=lambda r: interaction_order([r.results["interaction"].iloc[0]])):
        results = run.results
        name = str(results["interaction"].iloc[0])
        rate = config_value(run, "dataset", "rate_hz")
        states = results[results["metric"].isin(["mean_duration_frames", "self_transition"])]
        per_state = states.pivot_table(index="rank", columns="metric", values="value")
        per_state = per_state.reset_index().rename(columns={"rank": "state"})
        per_state.columns.name = None
        if rate:
            per_state["mean_duration_s"] = per_state["mean_duration_frames"] / float(rate)
        blocks.append(ctx.table(per_state, f"model_{name}", f"Trained {run.dataset} model of "
                                f"{style.label(name)}: states in temporal order, mean duration "
                                "and self-transition probability"))
        figure = ctx.copy_figure(run, FIGURE, f"model_{name}",
                                 f"{style.label(name)}: follower training trajectories with "
                                 "the numbered Gaussians (2 SD), transition matrix and duration "
                                 "distributions (drawn by the run)")
        if figure is not None:
            blocks.append(figure)
        trans = results[results["metric"] == "transition_probability"]
        if not trans.empty and "to_state" in trans.columns:
            n = int(trans["state"].max()) + 1
            matrix = np.zeros((n, n))
            matrix[trans["state"].astype(int), trans["to_state"].astype(int)] = trans["value"]
            rank = (results[results["metric"] == "temporal_rank"]
                    .set_index("state")["value"].astype(int))
            order = [int(s) for s in rank.sort_values().index]
            fig, axes = figure_grid(figsize=(4.6, 4.0))
            plot_transition_matrix(matrix, order=order, ax=axes[0, 0])
            axes[0, 0].set_title(f"{style.label(name)}: transition matrix")
            blocks.append(ctx.figure(fig, f"transitions_{name}", f"{style.label(name)}: "
                                     "transition probabilities between states numbered in "
                                     "temporal order"))
    names = {str(r.results["interaction"].iloc[0]) for r in runs}
    for wanted in ("handshake", "rocket_fist_bump"):
        if wanted not in names:
            blocks.append(ctx.missing("model_inspection", f"the {style.label(wanted)} model"))
    return blocks


SECTION = Section("Trained models", order=60,
                  intro=(Paragraph(f"The paper: {paper.INSPECTION_FINDING}."),),
                  artefacts={"model_inspection": model_inspection_figures})
