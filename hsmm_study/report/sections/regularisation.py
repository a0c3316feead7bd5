"""Regularisation: predictions and jaggedness per ``reg`` (the ``regularisation``
experiment)."""

from __future__ import annotations

from hsmm_study.experiments.regularisation import FIGURE, STATISTICS_TABLE
from hsmm_study.plotting import style
from hsmm_study.report import paper
from hsmm_study.report.context import Context, figure_grid, interaction_order, run_table
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section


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
    blocks: list[Block] = [ctx.table(wide, "regularisation", "Position MSE (m²) and "
                                     "jaggedness (mean absolute second difference, m/step²) "
                                     f"per reg; paper's reg = {paper.REG_TEXT}")]
    fig, axes = figure_grid(1, 2, figsize=(10.0, 3.8))
    for ax, metric, ylabel in ((axes[0, 0], "mse_position", "position MSE (m²)"),
                               (axes[0, 1], "jaggedness", "jaggedness (m/step²)")):
        for j, name in enumerate(interaction_order(table["interaction"])):
            block = table[(table["interaction"] == name) & (table["metric"] == metric)]
            block = block.sort_values("reg")
            ax.errorbar(block["reg"], block["mean"], yerr=block["sd"], marker="o",
                        capsize=2, label=style.label(name),
                        color=style.colour(name, j))
            if metric == "jaggedness":
                truth = table[(table["interaction"] == name)
                              & (table["metric"] == "jaggedness_truth")]["mean"]
                if not truth.empty:
                    ax.axhline(float(truth.iloc[0]), linestyle=":", linewidth=0.8,
                               color=style.colour(name, j))
        ax.set_xscale("log")
        ax.set_xlabel("covariance regularisation reg")
        ax.set_ylabel(ylabel)
        ax.axvline(paper.REG, color=style.colour("paper"), linewidth=0.6,
                   linestyle="--")
    axes[0, 1].set_title("dotted: the recorded follower's jaggedness", fontsize=8)
    axes[0, 0].legend()
    blocks.append(ctx.figure(fig, "regularisation_metrics", "Position MSE and jaggedness "
                             "against reg (mean ± SD over repeats; dashed line: the "
                             f"paper's reg = {paper.REG_TEXT})"))
    copied = ctx.copy_figure(runs[0], FIGURE, "regularisation_predictions",
                             "Predicted follower positions against the ground truth for each "
                             "reg (first test demonstration, repeat 0; drawn by the run)")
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
