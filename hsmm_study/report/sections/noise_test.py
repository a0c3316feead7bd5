"""HSMM vs HMM on noise: the position MSE when the leader is noise, with the
regularisation ablation (the ``noise_test`` experiment)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.experiments.noise_test import EXAMPLE_FIGURE, STATISTICS_TABLE
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_noise_test
from hsmm_study.report import claims, paper
from hsmm_study.report.context import Context, figure_grid, run_statistics
from hsmm_study.report.document import Block, Paragraph, format_number
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.units import in_unit, mse_unit, position_unit


def noise_test_figures(ctx: Context) -> list[Block]:
    """Figure and table: HSMM vs HMM with the leader replaced by noise, and the verdict."""
    all_runs, runs, setting = ctx.main_runs("noise_test", "the HSMM-vs-HMM noise test")
    alpha, stats = run_statistics(runs, STATISTICS_TABLE)
    position = stats[stats["metric"] == "mse_position"]
    unit = mse_unit(runs)
    u = f" {unit}" if unit else ""
    blocks = ctx.paired_table(claims.with_verdict(position), "noise_test", "Noise test, "
                              f"follower position MSE{in_unit(unit)}, {setting}: mean and SD "
                              "over repeats", "the HSMM", alpha)
    avg = position[position["interaction"] == "average"].set_index("approach")
    if {"hsmm", "hmm"} <= set(avg.index):
        hsmm, hmm = float(avg.at["hsmm", "mean"]), float(avg.at["hmm", "mean"])
        p = float(avg.at["hmm", "p"])
        if not np.isfinite(p) or p >= alpha:
            verdict = "not significantly different"
        else:
            verdict = "the HSMM better" if hsmm < hmm else "the HMM better"
        blocks.append(Paragraph(
            f"Measured here (average over interactions): HSMM {format_number(hsmm)}{u}, "
            f"HMM {format_number(hmm)}{u}, p = {format_number(p)} (primary test): {verdict}; "
            "the interactions where the HMM is better are listed in the key results. "
            f"The paper: {paper.NOISE_FINDING}."))
    fig, axes = figure_grid(figsize=(style.MAX_FIGURE_WIDTH, 4.2))
    plot_noise_test(position, ax=axes[0, 0], unit=position_unit(runs))
    blocks.append(ctx.figure(fig, "noise_test", "Leader replaced by Gaussian noise: follower "
                             "position MSE of HSMM and HMM (lower is better; mean ± SD, "
                             "min-max). Compare the two bars of each interaction: a label "
                             "says where the HMM is significantly better or worse than the "
                             f"HSMM (p < {alpha:g}) and by how much; with only timing to go "
                             "on, the paper expects the HSMM lower"))
    copied = ctx.copy_figure(runs[0], EXAMPLE_FIGURE, "noise_test_example",
                             "Noise test, an example drawn by the run: one test "
                             "demonstration's follower position predicted by both models "
                             "(colours) against the recorded one (black, dashed); look at "
                             "which model follows the recorded timing")
    if copied is not None:
        blocks.append(copied)
    blocks.extend(_noise_test_ablation(ctx, all_runs))
    return blocks


def _noise_test_ablation(ctx: Context, runs: list[Run]) -> list[Block]:
    """Table: HSMM and HMM position MSE and the t-test's p per regularisation setting."""
    def per_model(chosen: list[Run]) -> pd.Series:
        stats = run_statistics(chosen, STATISTICS_TABLE)[1]
        part = stats[(stats["metric"] == "mse_position")
                     & (stats["interaction"] == "average")].set_index("approach")
        return pd.Series({"hsmm_mean": part.at["hsmm", "mean"],
                          "hmm_mean": part.at["hmm", "mean"], "p": part.at["hmm", "p"],
                          "p_welch": part.at["hmm", "p_welch"] if "p_welch" in part else None})

    return ctx.reg_ablation(runs, per_model,
                            lambda frame: frame.T.rename_axis("regularisation").reset_index(),
                            "noise_test_regularisation", "Regularisation ablation of the noise "
                            "test: follower position MSE ("
                            f"{mse_unit(runs) + ', ' if mse_unit(runs) else ''}"
                            "average over interactions) of the "
                            "HSMM and the HMM, the primary test's p and the Welch p, per setting "
                            "of the covariance regularisation (reg = {reg})")


INTRO = (
    Paragraph("The leader's data is replaced by Gaussian noise in training and "
              "conditioning, so only timing can predict the follower."),
)

SECTION = Section("HSMM vs HMM on noise", order=90, intro=INTRO,
                  artefacts={"noise_test": noise_test_figures})
