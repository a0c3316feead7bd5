"""Limitations: what the runs behind this report cannot show, with their numbers from the
runs' tables."""

from __future__ import annotations

import pandas as pd

from hsmm_study.experiments.model_comparison import STATISTICS_TABLE as COMPARISON_TABLE
from hsmm_study.report.context import Context, config_value, main_runs, run_table
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section
from hsmm_study.report.sections.data import dataset_description, study_source
from hsmm_study.report.sections.pepper_trials import human_model


def _span(values: pd.Series, fmt: str = "{:.0f}") -> str:
    low, high = fmt.format(values.min()), fmt.format(values.max())
    return low if low == high else f"{low}-{high}"


def limitations(ctx: Context) -> list[Block]:
    """What the data and the set-up cannot show: dataset size and origin, what was not
    measured, which parts are simulated."""
    items = []
    datasets = sorted({r.dataset for runs in ctx.runs.values() for r in runs
                       if r.experiment != "study_analysis"})
    for name in datasets:
        description = dataset_description(name)
        if description:
            items.append(f"Data: {description}. All results of this report come from "
                         "it; none from the paper's dataset, which is not public in full.")
    runs, _ = main_runs(ctx.runs_of("model_comparison"))
    if runs:
        stats = run_table(runs, COMPARISON_TABLE)
        if {"n_train", "n_test"} <= set(stats.columns):
            per = stats[(stats["interaction"] != "average") & stats["n_test"].notna()]
            if not per.empty:
                worth = _span(100.0 / per["n_test"], "{:.0f}")
                items.append(
                    f"Size: each interaction is tested on {_span(per['n_test'])} held-out "
                    "demonstrations and trained on "
                    f"batches of {int(per['n_train'].max())}; one test demonstration is "
                    f"{worth} percentage points of an interaction's accuracy. "
                    "The repeats resample the same demonstrations, so they narrow the "
                    "uncertainty of the training batch, not of the test set; the CIs say how "
                    "much the conclusions rest on few recordings.")
    items.append("Not measured: why this package's accuracy and errors differ from the "
                 "paper's under the paper's own regularisation (its data is not "
                 "public in full, so the difference cannot be separated into data and code).")
    study = ctx.runs_of("study_analysis")
    if study and not config_value(study[-1], "study", "ratings"):
        items.append(f"User study: {study_source(study[-1])}; its tables show the analysis, "
                     "not a finding about people.")
    pepper = ctx.runs_of("pepper_trials")
    if pepper:
        humans = {"responsive": "a recorded hand that moves towards Pepper's in the contact "
                                "phase (the responsive human)",
                  "replay": "a recorded hand replayed open loop"}
        shown = "; ".join(humans.get(h, f"the `{h}` human model")
                          for h in sorted({human_model(run) for run in pepper}))
        items.append("Simulation: Pepper is a kinematic model of its right arm in pybullet "
                     "(this package's URDF, position-controlled motors), the human is "
                     f"{shown} (see the simulation section for the human model and the "
                     "placements); no robot or person took part.")
    return [Paragraph("\n".join(f"- {item}" for item in items))]


SECTION = Section("Limitations", order=20, artefacts={"limitations": limitations})
