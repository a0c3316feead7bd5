"""Trained models: states, transitions and durations of one model per interaction (the
``model_inspection`` experiment)."""

from __future__ import annotations

from hsmm_study.experiments.model_inspection import FIGURE
from hsmm_study.plotting import style
from hsmm_study.report import paper
from hsmm_study.report.context import Context, config_value, interaction_order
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
                                 f"{style.label(name)}: top, the follower's training "
                                 "trajectories (grey) with each state's Gaussian (2 SD), "
                                 "numbered in temporal order: do the states tile the path in "
                                 "order? Middle, the transition matrix: a left-to-right model "
                                 "has its mass just right of the diagonal. Bottom, each state's "
                                 "duration distribution: how long the model expects it to last")
        if figure is not None:
            blocks.append(figure)
    names = {str(r.results["interaction"].iloc[0]) for r in runs}
    for wanted in ("handshake", "rocket_fist_bump"):
        if wanted not in names:
            blocks.append(ctx.missing("model_inspection", f"the {style.label(wanted)} model"))
    return blocks


SECTION = Section("Trained models", order=60,
                  intro=(Paragraph(f"The paper: {paper.INSPECTION_FINDING}."),),
                  artefacts={"model_inspection": model_inspection_figures})
