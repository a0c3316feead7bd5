"""Key results: one sentence per headline number, each built from a table a run wrote."""

from __future__ import annotations

import pandas as pd

from hsmm_study.experiments.classifier_accuracy import ACCURACY_TABLE
from hsmm_study.experiments.model_comparison import STATISTICS_TABLE as COMPARISON_TABLE
from hsmm_study.experiments.noise_test import STATISTICS_TABLE as NOISE_TABLE
from hsmm_study.report import claims, paper
from hsmm_study.report.context import (
    Context,
    by_reg_setting,
    concat_results,
    main_runs,
    reg_label,
    reg_value,
    run_table,
)
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.pepper_trials import (
    at_placement,
    human_model,
    main_placement,
    pepper_runs,
    pooled_reach,
    pooled_tests,
)
from hsmm_study.report.sections.units import mse_unit

#: Observed fractions of the classifier quoted in the key results (the paper's extremes).
KEY_FRACTIONS = (0.1, 0.6)


def _setting_note(setting: str, runs: list[Run]) -> str:
    return f"{runs[-1].dataset}, {setting}, reg = {reg_value(runs)}"


#: The Pepper metrics of the key results, and their words.
PEPPER_KEY_METRICS = ("distance_mean", "contact_reached", "sparc", "log_dimensionless_jerk")
PEPPER_METRIC_LABELS = {
    "distance_mean": "Mean palm-to-palm distance (m; lower is better)",
    "contact_reached": "Contact reached inside the human's contact phase (share of demos)",
    "sparc": "SPARC smoothness of Pepper's palm speed (higher is smoother)",
    "log_dimensionless_jerk": "Log dimensionless jerk of Pepper's palm path (higher is "
                              "smoother)",
}


def _placement_text(placement: dict) -> str:
    return ", ".join(f"{k.replace('_', ' ')} {v:+g} m" if k == "height_offset"
                     else f"{k.replace('_', ' ')} {v:g} m" for k, v in placement.items())


def _pepper_key_results(ctx: Context) -> list[tuple[str, list[str]]]:
    """(lead-in, sentences) of the Pepper trials: reach at the main placement, the winners
    there, wins at reachable and unreachable placements, and the human-model ablation."""
    pepper, ablation = pepper_runs(ctx)
    if not pepper:
        return []
    pooled = pooled_tests(pepper)
    main = main_placement(concat_results(pepper), pepper)
    reach = pooled_reach(pepper)
    sentences = []
    at_main = at_placement(reach, main) if reach is not None else pd.DataFrame()
    if not at_main.empty:
        sentences.append(f"At the main placement ({_placement_text(main)}) Pepper can reach "
                         f"{100 * float(at_main['reach_feasibility'].iloc[0]):.1f} % of the "
                         "contact-phase frames of the contact test demonstrations.")
    sentences.extend(claims.placement_claims(pooled, main, PEPPER_KEY_METRICS,
                                             PEPPER_METRIC_LABELS))
    if reach is not None:
        sentences.extend(claims.placement_win_claims(
            pooled, reach, ("distance_mean", "contact_reached"), labels=PEPPER_METRIC_LABELS))
    found = [(f"Simulated Pepper trials (`tables/pepper_placement_tests.csv`, "
              f"`tables/pepper_reach_feasibility.csv`; human: `{human_model(pepper[-1])}`; "
              "paired t-tests over the contact interactions' test demonstrations, Holm over "
              "placements):", sentences)]
    for human, runs in ablation.items():
        found.append((f"The same at the main placement with the human `{human}` "
                      f"(`tables/pepper_placement_tests_{human}.csv`):",
                      claims.placement_claims(pooled_tests(runs), main,
                                              PEPPER_KEY_METRICS[:2], PEPPER_METRIC_LABELS)))
    return found


def key_results(ctx: Context) -> list[Block]:
    """The report's key results: one sentence per finding, built from the statistics tables
    the runs wrote (direction, effect with 95 % CI, test, p), reversals stated beside wins."""
    blocks: list[Block] = [Paragraph(
        "Each sentence below is generated from a table of this report (named in its bullet "
        "list's lead-in); differences are an approach minus the one it is tested against, lower "
        "errors are better, and "
        "`better` needs p < alpha of the primary test. The primary test of the repeated "
        "experiments is the corrected resampled t-test (repeats share their training and test "
        "demonstrations; see the model-comparison section).")]

    def section(lead: str, sentences: list[str]) -> None:
        if sentences:
            blocks.append(Paragraph(lead))
            blocks.append(Paragraph("\n".join(f"- {s}" for s in sentences)))

    for experiment, table, quantity, lead in (
            ("model_comparison", COMPARISON_TABLE, "follower position MSE",
             "Model comparison (`tables/model_comparison_mse_position.csv`), each approach "
             "against `hsmm`"),
            ("noise_test", NOISE_TABLE, "follower position MSE with the leader replaced by noise",
             "HSMM vs HMM on noise (`tables/noise_test.csv`)")):
        runs, setting = main_runs(ctx.runs_of(experiment))
        if not runs:
            blocks.append(ctx.missing(experiment, f"the {experiment.replace('_', ' ')}"))
            continue
        stats = run_table(runs, table)
        section(f"{lead}; {_setting_note(setting, runs)}:",
                claims.paired_claims(stats, quantity, mse_unit(runs)))
    runs, setting = main_runs(ctx.runs_of("classifier_accuracy"))
    if runs:
        accuracy = run_table(runs, ACCURACY_TABLE)
        sentences = claims.accuracy_claims(accuracy, KEY_FRACTIONS, paper.CLASSIFIER_ACCURACY,
                                           paper.CLASSIFIER_METHOD.replace("_", " "))
        for other, chosen in list(by_reg_setting(ctx.runs_of("classifier_accuracy")).items())[1:]:
            other_acc = run_table(chosen, ACCURACY_TABLE)
            other_sentences = claims.accuracy_claims(other_acc, KEY_FRACTIONS[-1:])
            sentences.extend(f"Under {reg_label(other)}: {s[0].lower()}{s[1:]}"
                             for s in other_sentences)
        section("Classifier accuracy (`tables/classifier_accuracy.csv`), "
                f"{_setting_note(setting, runs)}; CIs over the test demonstrations:", sentences)
    else:
        blocks.append(ctx.missing("classifier_accuracy", "the classifier accuracy"))
    for lead, sentences in _pepper_key_results(ctx):
        section(lead, sentences)
    selection = ctx.runs_of("hyperparameters")
    if selection:
        scores = concat_results(selection)
        if "n_states" in scores.columns:
            section("Model selection (`tables/model_selection.csv`):",
                    claims.selection_edge_claims(scores))
    return blocks


SECTION = Section("Key results", order=10, artefacts={"key_results": key_results})
