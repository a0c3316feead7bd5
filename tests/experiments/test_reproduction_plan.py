"""The reproduction plan reads the experiment registry (names and ``repeated``)."""

from __future__ import annotations

import pytest

from hsmm_study.experiments.registry import experiments
from hsmm_study.reproduction import PLAN_YAML, plan, read_plan


def test_repeats_go_to_the_repeated_experiments_only():
    steps = plan("quick", repeats=5)
    assert {s.experiment for s in steps} <= set(experiments())
    for step in steps:
        added = "repeats=5" in step.overrides
        assert added == experiments()[step.experiment].repeated, step.name
    assert {s.experiment for s in steps if "repeats=5" in s.overrides} >= {
        "model_comparison", "classifier_accuracy", "noise_test", "regularisation"}
    assert "repeats=5" not in next(s for s in steps if s.experiment == "pepper_trials").overrides


def test_a_step_of_no_registered_experiment_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "plan.yaml"
    text = PLAN_YAML.read_text(encoding="utf-8").replace(
        "\nprofiles:", "\n  - {name: extra, config: report/no_such_experiment}\nprofiles:")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=r"plan.yaml: step 'extra' runs config "
                                         r"'report/no_such_experiment', whose name is no "
                                         r"experiment of \[.*'model_comparison'"):
        read_plan(path)
