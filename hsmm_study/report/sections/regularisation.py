"""Regularisation: predictions and jaggedness per ``reg`` (the ``regularisation``
experiment)."""

from __future__ import annotations

from hsmm_study.experiments.regularisation import FIGURE, STATISTICS_TABLE
from hsmm_study.plotting import style
from hsmm_study.report import paper
from hsmm_study.report.context import Context, figure_grid, interaction_order, run_table
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.units import in_unit, mse_unit, step_unit


def regularisation_figures(ctx: Context) -> list[Block]:
    """Figures and table: MSE and jaggedness per reg, and predictions against ground truth."""
    runs = ctx.required_runs("regularisation", "the regularisation sweep")
    table = run_table(runs, STATISTICS_TABLE)
    wide = table.pivot_table(index=["interaction", "reg"], columns="metric",
                             values=["mean", "sd"], sort=False)
    wide.columns = [f"{metric}_{stat}" for stat, metric in wide.columns]
    wide = wide.reset_index()
    order = [c for m in ("mse_position", "jaggedness", "jaggedness_truth")
             for c in (f"{m}_mean", f"{m}_sd") if c in wide.columns]
    rank = {name: i for i, name in enumerate(interaction_order(wide["interaction"]))}
    wide = wide[["interaction", "reg", *order]].sort_values(
        ["interaction", "reg"], ascending=[True, False],
        key=lambda col: col.map(rank) if col.name == "interaction" else col)
    mse, jag = mse_unit(runs), step_unit(runs)
    jag_text = f", {jag}" if jag else ""
    blocks: list[Block] = [ctx.table(wide, "regularisation", f"Position MSE{in_unit(mse)} and "
                                     "jaggedness (mean absolute second difference"
                                     f"{jag_text}) per reg; paper's reg = {paper.REG_TEXT}")]
    fig, axes = figure_grid(2, 1, figsize=(style.MAX_FIGURE_WIDTH, 7.0), sharex=True)
    for ax, metric, ylabel in ((axes[0, 0], "mse_position", f"position MSE{in_unit(mse)}"),
                               (axes[1, 0], "jaggedness", f"jaggedness{in_unit(jag)}")):
        for j, name in enumerate(interaction_order(table["interaction"])):
            block = table[(table["interaction"] == name) & (table["metric"] == metric)]
            block = block.sort_values("reg")
            ax.errorbar(block["reg"], block["mean"], yerr=block["sd"], capsize=2,
                        **style.series_style(name, j))
            if metric == "jaggedness":
                truth = table[(table["interaction"] == name)
                              & (table["metric"] == "jaggedness_truth")]["mean"]
                if not truth.empty:
                    ax.axhline(float(truth.iloc[0]), linestyle=":", linewidth=0.8,
                               color=style.colour(name, j))
        ax.set_xscale("log")
        ax.set_ylabel(ylabel)
        ax.axvline(paper.REG, color=style.colour("paper"), linewidth=0.6,
                   linestyle="--", label=f"the paper's reg = {paper.REG_TEXT}")
    axes[1, 0].set_xlabel("covariance regularisation reg (its scale: the hyperparameter table)")
    axes[1, 0].set_title("dotted: the recorded follower's jaggedness",
                         fontsize=style.MIN_FONT_PT)
    style.legend_outside(axes[0, 0])
    blocks.append(ctx.figure(fig, "regularisation_metrics", "Position MSE (top) and "
                             "jaggedness (bottom) against reg, one line per interaction (mean "
                             "± SD over repeats). Look for the reg where the error is low and "
                             "the jaggedness is near the recorded follower's (dotted); dashed "
                             f"line: the paper's reg = {paper.REG_TEXT}"))
    copied = ctx.copy_figure(runs[0], FIGURE, "regularisation_predictions",
                             "Predicted follower positions (colour) against the recorded ones "
                             "(black, dashed) for each reg, each position dim named at its "
                             "line's end (first test demonstration, repeat 0): compare how "
                             "smoothly each follows the recorded path; its jaggedness is in "
                             "its title")
    if copied is not None:
        blocks.append(copied)
    return blocks


INTRO = (
    Paragraph("Predictions against the ground truth for each `reg`, with the "
              "jaggedness of the prediction (mean absolute second difference of the "
              "predicted follower positions). The paper compared reg in "
              f"{{{', '.join(paper.exponent(r) for r in paper.REGULARISATION_VALUES)}}} "
              f"(absolute) and used {paper.REG_TEXT}; here each reg is applied with "
              "the run's `reg_scale` (hyperparameter table; by default relative to "
              "each dimension's training variance)."),
)

SECTION = Section("Regularisation", order=50, intro=INTRO,
                  artefacts={"regularisation": regularisation_figures})
