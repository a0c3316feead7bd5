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


def _profile_last(steps, profile: str) -> bool:
    """Each step's overrides end with the profile's (so they win over the step's own)."""
    tail = tuple(read_plan()["profiles"][profile])
    return all(s.overrides[len(s.overrides) - len(tail):] == tail for s in steps)


def test_quick_runs_fewer_placements_and_demos_than_full():
    """Issue 19: the quick profile's Pepper steps sweep at most 2 x 2 placements (against
    the full profile's sweep) with one test demonstration per interaction, on fewer
    synthetic demonstrations; its overrides close every step. Composed: the Pepper steps
    and one other (every quick step: the slow test below)."""
    from hsmm_study.sim.config import placements
    from tests.runs import compose_configs

    quick, full = plan("quick"), plan("full")
    assert _profile_last(quick, "quick")
    pepper = [s for s in quick if s.experiment == "pepper_trials"]
    other = next(s for s in quick if s.experiment != "pepper_trials")
    *pepper_cfgs, other_cfg, full_cfg, default = compose_configs(
        [*(s.overrides for s in pepper), other.overrides,
         next(s for s in full if s.experiment == "pepper_trials").overrides,
         ["dataset=synthetic"]])
    derived = (-0.45, 0.75)  # a main condition off the sweep adds a row and a column
    full_sim = full_cfg.sim
    assert len(pepper_cfgs) == 2
    for cfg in pepper_cfgs:
        assert len(placements(cfg.sim, main=derived)) <= 4 < len(placements(full_sim,
                                                                           main=derived))
        assert cfg.sim.max_test_demos == 1 and full_sim.max_test_demos is None
    n_default = default.dataset.n_demos_per_interaction
    assert all(cfg.dataset.n_demos_per_interaction < n_default
               for cfg in (*pepper_cfgs, other_cfg))


@pytest.mark.slow
def test_every_quick_step_composes_with_fewer_demos():
    """Every step of the quick profile composes, on fewer synthetic demonstrations than
    the default (16 compositions; the fast test above composes three of them)."""
    from tests.runs import compose_configs

    quick = plan("quick")
    *configs, default = compose_configs([*(s.overrides for s in quick), ["dataset=synthetic"]])
    assert len(configs) == len(quick)
    n_default = default.dataset.n_demos_per_interaction
    for step, cfg in zip(quick, configs, strict=True):
        assert cfg.dataset.name == "synthetic", step.name
        assert cfg.dataset.n_demos_per_interaction < n_default, step.name
