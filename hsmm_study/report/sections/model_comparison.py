"""Model comparison: the follower-prediction MSE per approach and its tests, with the
regularisation ablation (the ``model_comparison`` experiment)."""

from __future__ import annotations

import pandas as pd

from hsmm_study.experiments.model_comparison import STATISTICS_TABLE
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_model_comparison
from hsmm_study.report import claims, paper
from hsmm_study.report.context import Context, figure_grid, interaction_order, run_statistics
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.units import in_unit, mse_unit, position_unit, velocity_unit


def model_comparison_figures(ctx: Context) -> list[Block]:
    """Figures and table: MSE per approach per interaction and averaged, each approach marked
    where it is significantly better or worse than the HSMM (with the relative difference)."""
    all_runs, runs, setting = ctx.main_runs("model_comparison", "the model comparison")
    alpha, stats = run_statistics(runs, STATISTICS_TABLE)
    unit = position_unit(runs)
    blocks: list[Block] = []
    for metric, shown in (("mse_position", mse_unit(runs) or "unit of the data²"),
                          ("mse_all", "mixed units")):
        part = stats[stats["metric"] == metric]
        if part.empty:
            continue
        blocks.extend(ctx.paired_table(claims.with_verdict(part), f"model_comparison_{metric}",
                                   f"Model comparison, {style.label(metric)} ({shown}), "
                                   f"{setting}: mean and SD over {int(part['n'].max())} repeats",
                                   "`hsmm`", alpha))
    position = stats[stats["metric"] == "mse_position"]
    per = position[position["interaction"] != "average"]
    avg = position[position["interaction"] == "average"]
    # two rows (per interaction, then the average) at the text column's width
    fig, axes = figure_grid(2, 1, figsize=(style.MAX_FIGURE_WIDTH, 8.0),
                            gridspec_kw={"height_ratios": [1.3, 1.0]})
    plot_model_comparison(per, metric="mse_position", ax=axes[0, 0], unit=unit)
    axes[0, 0].set_title("per interaction")
    plot_model_comparison(avg, metric="mse_position", ax=axes[1, 0], unit=unit)
    axes[1, 0].set_title("average over interactions")
    blocks.append(ctx.figure(fig, "model_comparison", "Follower position MSE per approach "
                             "(lower is better): bars mean ± SD over repeats, thin lines "
                             "min-max. Look for the labels above the bars: an approach "
                             f"significantly better or worse than `hsmm` (p < {alpha:g}, "
                             "corrected resampled t) with its difference relative to it; "
                             "no label: no significant difference"))
    blocks.extend(_model_comparison_ablation(ctx, all_runs))
    return blocks


def _model_comparison_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: the `hsmm` approach's position MSE per regularisation setting."""
    def hsmm_mse(chosen: list[Run]) -> pd.Series:
        stats = run_statistics(chosen, STATISTICS_TABLE)[1]
        part = stats[(stats["metric"] == "mse_position") & (stats["approach"] == "hsmm")]
        return part.set_index("interaction")["mean"]

    return ctx.reg_ablation(runs, hsmm_mse, lambda frame: frame.loc[interaction_order(
                                frame.index)].rename_axis("interaction").reset_index(),
                            "model_comparison_regularisation",
                            "Regularisation ablation: follower position MSE"
                            f"{in_unit(mse_unit(runs))} of the `hsmm` "
                            "approach, mean over repeats, per setting of the covariance "
                            "regularisation (reg = {reg}): relative to each dimension's training "
                            "variance (the default), absolute (in "
                            f"{_absolute_units(runs)}), and the "
                            "reference implementation's schedule (absolute reg at k-bins, reg² "
                            "per M-step)")


def _absolute_units(runs: list[Run]) -> str:
    """The units of an absolute reg: the position unit² and the velocity unit²."""
    position, velocity = mse_unit(runs), velocity_unit(runs)
    if not position:
        return "the data's units squared"
    return f"{position} and ({velocity})²" if velocity else position


INTRO = (
    Paragraph("Approaches: `hsmm` (one HSMM per interaction on positions and "
              "velocities), `position_only`, `single_model` (one HSMM over all "
              "interactions), `hmm` (one HMM per interaction) and, beyond the "
              "paper, `mean_trajectory` (a baseline that ignores the leader). "
              "Metric: the MSE between predicted and recorded follower trajectory "
              "pooled over all test steps. "
              f"The paper: {paper.MODEL_COMPARISON_FINDING}."),
)

SECTION = Section("Model comparison", order=70, intro=INTRO,
                  artefacts={"model_comparison": model_comparison_figures})
