"""User study: descriptives, ANOVA, pairwise tests, would-repeat answers and demographics
(the ``study_analysis`` experiment)."""

from __future__ import annotations

import pandas as pd

from hsmm_study.plotting import study as plot_study
from hsmm_study.plotting.style import MAX_FIGURE_WIDTH, mark_simulated
from hsmm_study.report import paper
from hsmm_study.report.context import Context, config_value, figure_grid
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.data import SIMULATED_SOURCE, study_source
from hsmm_study.study.pipeline import (
    ANOVA_TABLE,
    DEMOGRAPHICS_TABLE,
    DESCRIPTIVES_TABLE,
    EXCLUSIONS_TABLE,
    NONPARAMETRIC_TABLE,
    PAIRWISE_TABLE,
    WOULD_REPEAT_TABLE,
    WOULD_REPEAT_TESTS_TABLE,
)


def _study_csv(run: Run, filename: str) -> pd.DataFrame | None:
    path = run.folder / filename
    return pd.read_csv(path) if path.is_file() else None


def user_study_tables(ctx: Context) -> list[Block]:
    """Tables and figures of the user study, labelled with their data source."""
    runs = ctx.required_runs("study_analysis", "the user-study analysis")
    run = runs[-1]
    source = study_source(run)
    simulated = source.startswith(SIMULATED_SOURCE)
    tag = "SIMULATED. " if simulated else ""

    def label(fig):
        if simulated:
            mark_simulated(fig)
        return fig

    blocks: list[Block] = [Paragraph(f"Data: {source}.")]
    descriptives = _study_csv(run, DESCRIPTIVES_TABLE)
    pairwise = _study_csv(run, PAIRWISE_TABLE)
    alpha = float(config_value(run, "study", "alpha", default=0.05))
    scale = (int(config_value(run, "study", "scale_min", default=1)),
             int(config_value(run, "study", "scale_max", default=7)))
    if descriptives is not None:
        blocks.append(ctx.table(descriptives, "study_descriptives", "User study: rating per "
                                "item and condition (participant means over their trials)"))
        fig, axes = figure_grid(figsize=(MAX_FIGURE_WIDTH, 4.6))
        plot_study.plot_item_means(descriptives, pairwise, alpha=alpha, scale=scale,
                                   ax=axes[0, 0])
        axes[0, 0].set_ylabel(f"mean rating ± SD ({scale[0]}–{scale[1]} scale)")
        blocks.append(ctx.figure(label(fig), "study_item_means", f"{tag}Item means ± SD "
                                 "per condition (higher is better). A bracket marks an item "
                                 "where the conditions differ (Holm-corrected paired t-test "
                                 f"p < {alpha:g}; * / ** / ***: p below {alpha:g}, "
                                 f"{alpha / 5:g}, {alpha / 50:g}) and names the condition "
                                 "rated higher with Cohen's d_z"))
    for filename, name, caption in (
            (ANOVA_TABLE, "anova", "Repeated-measures ANOVA per item (pingouin columns)"),
            (PAIRWISE_TABLE, "pairwise", "Paired t-tests per item (Holm-corrected `p_corr`, "
                                         "Cohen's d_z; `verdict`: the condition rated "
                                         "higher where p_corr < alpha)"),
            (NONPARAMETRIC_TABLE, "nonparametric",
             "Wilcoxon signed-rank and Friedman tests per item")):
        frame = _study_csv(run, filename)
        if frame is not None and filename == PAIRWISE_TABLE and "p_corr" in frame:
            frame = frame.assign(verdict=[plot_study.pair_mark(row, alpha=alpha)
                                          or "no significant difference"
                                          for row in frame.itertuples(index=False)])
        if frame is not None:
            blocks.append(ctx.table(frame, f"study_{name}", f"User study: {caption}"))
    repeat = _study_csv(run, WOULD_REPEAT_TABLE)
    if repeat is not None:
        repeat = repeat.copy()
        repeat["paper"] = repeat["condition"].map(paper.STUDY_WOULD_REPEAT)
        blocks.append(ctx.table(repeat, "study_would_repeat", "Would you like to have the "
                                "interaction again: answers per condition beside the "
                                "paper's (16 of 28 yes for the HSMM algorithm, slightly "
                                "fewer than for the hard-coded one)"))
        fig, axes = figure_grid(figsize=(5.0, 4.0))
        plot_study.plot_would_repeat(repeat, ax=axes[0, 0])
        blocks.append(ctx.figure(label(fig), "study_would_repeat", f"{tag}Would-repeat "
                                 "answers per condition (yes / all answers in the bar): "
                                 "compare the green parts; the tests below say whether the "
                                 "gap is more than chance"))
        tests = _study_csv(run, WOULD_REPEAT_TESTS_TABLE)
        if tests is not None:
            blocks.append(ctx.table(tests, "study_would_repeat_tests", "Would-repeat "
                                    "answers tested per participant (the trials of one person "
                                    "are not independent): R's McNemar test with one trial "
                                    "per participant, the clustered McNemar test (Durkalski "
                                    "et al. 2003) with several; `p_exact`: exact sign test "
                                    "over the participants who said yes more often in one "
                                    "condition (`more_yes_A` / `more_yes_B`)"))
    demographics = _study_csv(run, DEMOGRAPHICS_TABLE)
    if demographics is not None:
        demographics = demographics.copy()
        paper_cells = []
        for row in demographics.itertuples(index=False):
            if row.variable == "age":
                paper_cells.append(f"{paper.STUDY_AGE_MEAN} ± {paper.STUDY_AGE_SD}")
            elif row.variable == "gender" and str(row.level) in paper.STUDY_GENDER:
                paper_cells.append(str(paper.STUDY_GENDER[str(row.level)]))
            else:
                paper_cells.append(None)
        demographics["paper"] = paper_cells
        blocks.append(ctx.table(demographics, "study_demographics", "Pre-questionnaire "
                                "(included participants) beside the paper's (14 "
                                "analysed: age 24.29 ± 2.76, 3 female, 11 male)"))
    exclusions = _study_csv(run, EXCLUSIONS_TABLE)
    if exclusions is not None:
        listed = ", ".join(map(str, exclusions["participant"])) or "none"
        blocks.append(Paragraph(f"Excluded participants: {len(exclusions)} ({listed}); the "
                                f"paper recruited {paper.STUDY_RECRUITED} and analysed "
                                f"{paper.STUDY_PARTICIPANTS}."))
    return blocks


INTRO = (
    Paragraph("Within-subject design as in the paper: each participant rates "
              "seven items after every trial with the HSMM and the hard-coded "
              "algorithm (two trials each); per participant and condition the mean "
              "of the trials is analysed."),
)

SECTION = Section("User study", order=110, intro=INTRO,
                  artefacts={"user_study": user_study_tables})
