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


def test_quick_runs_fewer_placements_and_demos_than_full():
    """Issue 19: the quick profile's Pepper steps sweep at most 2 x 2 placements (against
    the full profile's sweep) with one test demonstration per interaction, on fewer
    synthetic demonstrations; the other steps compose with the same overrides."""
    from hsmm_study.sim.config import placements
    from tests.runs import compose_configs

    quick, full = plan("quick"), plan("full")
    configs = dict(zip([s.name for s in quick], compose_configs([s.overrides for s in quick]),
                       strict=True))
    full_sim = compose_configs([next(s for s in full if s.experiment == "pepper_trials")
                                .overrides])[0].sim
    derived = (-0.45, 0.75)  # a main condition off the sweep adds a row and a column
    for name in (s.name for s in quick if s.experiment == "pepper_trials"):
        sim = configs[name].sim
        assert len(placements(sim, main=derived)) <= 4 < len(placements(full_sim, main=derived))
        assert sim.max_test_demos == 1 and full_sim.max_test_demos is None
    default = compose_configs([["dataset=synthetic"]])[0].dataset.n_demos_per_interaction
    assert all(cfg.dataset.n_demos_per_interaction < default for cfg in configs.values())
