"""Composition: schemas, group defaults and misspelt overrides."""

import importlib
import re

import pytest
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ValidationError

from hsmm_study.config import EXPERIMENT_SCHEMAS, GROUP_EXPERIMENTS
from tests.cli_runs import composition_error
from tests.experiments.conftest import compose_config


def test_default_config_is_the_headline_on_synthetic_data():
    cfg = compose_config([])
    assert cfg.experiment.name == "headline"
    assert cfg.dataset.name == "synthetic"
    assert cfg.model.kind == "hsmm"
    assert (cfg.seed, cfg.repeats, cfg.n_jobs) == (0, 3, -1)  # the headline uses all cores
    assert compose_config(["experiment=noise_test"]).n_jobs == 1
    assert dict(cfg.model.states_per_interaction) == {
        "hand_wave": 4, "handshake": 4, "rocket_fist_bump": 8, "parachute_fist_bump": 3}


@pytest.mark.parametrize("name", sorted(EXPERIMENT_SCHEMAS))
def test_every_experiment_file_composes_with_its_schema(name):
    cfg = compose_config([f"experiment={name}"])
    assert cfg.experiment.name == name
    assert cfg.experiment._metadata.object_type is EXPERIMENT_SCHEMAS[name]


def test_a_misspelt_key_fails_at_composition():
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(["experiment=model_comparison", "experiment.batchsize=3"])
    assert "Key 'batchsize' not in 'ModelComparisonConfig'" in str(info.value.__cause__)


def test_a_wrong_type_fails_at_composition():
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(["model.n_states=many"])
    assert isinstance(info.value.__cause__, ValidationError)


def _error(*overrides) -> str:
    """The one error line of ``hsmm-study OVERRIDES`` that do not compose (the console
    script's path from it to stderr and exit code 2: tests/test_cli_errors.py)."""
    err = composition_error(*overrides)
    assert len(err) == 1, err
    return err[0]


def test_a_misspelt_key_is_one_line_naming_the_valid_keys():
    message = _error("experiment=model_comparison", "experiment.batchsize=3")
    assert "experiment.batchsize" in message
    for key in ("batch_size", "approaches", "alpha"):
        assert key in message
    assert re.search("valid keys at the top level: .*repeats",
                     _error("repeat=5"))


def test_each_group_choice_has_its_own_keys():
    # A key counts for the choice that has it (Hydra composes every job of a sweep before
    # launching one: tests/test_cli_errors.py runs a sweep with a key one choice lacks).
    assert compose_config(["experiment=regularisation", "experiment.batch_size=4"]
                          ).experiment.batch_size == 4
    assert compose_config(["experiment=noise_test", "experiment.batch_size=4"]
                          ).experiment.batch_size == 4
    with pytest.raises(ConfigCompositionException):
        compose_config(["experiment=noise_test", "experiment.regs=[0.1]"])


def test_keys_whose_default_is_missing_can_be_set():
    # dataset=tidy leaves path, leader and rate_hz MISSING (???) until the user sets them.
    cfg = compose_config(["dataset=tidy", "dataset.path=x.csv", "dataset.leader=[a,b]",
                          "dataset.follower=[]", "dataset.rate_hz=30"])
    assert (cfg.dataset.path, cfg.dataset.rate_hz) == ("x.csv", 30)
    assert re.search("valid keys under dataset: .*path",
                     _error("dataset=tidy", "dataset.pth=x.csv"))


def test_a_key_under_an_empty_mapping_explains_how_to_add_it():
    # study.scales is an empty dict: a key under it is added with + (docs/study.md).
    assert re.search(r"empty mapping.*'\+study\.scales\.social=\.\.\.'.*'\+\+study\.scales=",
                     _error("experiment=study_analysis",
                            "study.scales.social=[fun]"))
    cfg = compose_config(["experiment=study_analysis", "+study.scales.social=[fun]"])
    assert dict(cfg.study.scales) == {"social": ["fun"]}
    cfg = compose_config(["experiment=study_analysis",
                          "++study.scales={social: [friendliness, connection]}"])
    assert dict(cfg.study.scales) == {"social": ["friendliness", "connection"]}


def test_valid_and_hydra_overrides_compose():
    cfg = compose_config(["experiment=classifier_accuracy", "experiment.fractions=[0.2,0.4]",
                          "model.reg=1e-3", "hydra.sweep.dir=x", "+extra=1", "seed=3"],
                         with_hydra=True)
    assert list(cfg.experiment.fractions) == [0.2, 0.4] and cfg.model.reg == 1e-3
    assert (cfg.hydra.sweep.dir, cfg.extra, cfg.seed) == ("x", 1, 3)


def test_the_saved_sweep_lists_its_parameters_under_the_sweeper():
    cfg = compose_config(["experiment=state_sweep"], with_hydra=True)
    assert cfg.experiment.name == "model_comparison"
    assert dict(cfg.hydra.sweeper.params) == {"model.n_states": "3,4,6,8",
                                              "model.reg": "1e-2,1e-3"}
    assert cfg.hydra.sweep.subdir == "experiment=state_sweep"  # the override string
    assert "n_jobs" in cfg.hydra.job.config.override_dirname.exclude_keys


@pytest.mark.parametrize("name, group", [("study_analysis", "study"), ("pepper_trials", "sim")])
def test_experiments_of_other_layers_are_registered_with_their_group(name, group):
    schemas = importlib.import_module(f"hsmm_study.{group}.config")
    cfg = compose_config([f"experiment={name}"])
    assert cfg.experiment.name == name
    assert cfg[group]._metadata.object_type is schemas.CONFIG_SCHEMA
    assert GROUP_EXPERIMENTS[name] == (group, schemas.CONFIG_SCHEMA)  # the registry's entry


@pytest.mark.parametrize("launcher, target", [
    ("local_parallel", "JoblibLauncher"), ("local_submitit", "LocalLauncher"),
    ("slurm", "SlurmLauncher")])
def test_launcher_configs_compose_to_their_plugins(launcher, target):
    cfg = compose_config([f"hydra/launcher={launcher}"], with_hydra=True)
    assert cfg.hydra.launcher._target_.endswith(target)
    if launcher == "slurm":
        assert cfg.hydra.launcher.cpus_per_task == 2 and cfg.hydra.launcher.partition is None


def test_a_slurm_job_runs_its_repeats_on_the_cpus_allocated_to_it(monkeypatch):
    """Issue 19: a job's n_jobs is its Slurm allocation (SLURM_CPUS_PER_TASK, which Slurm
    sets from the launcher's cpus_per_task), else 1; an experiment's own n_jobs and the
    command line still win; validated as an int."""
    from omegaconf import open_dict

    from hsmm_study.config_rules import validate_config

    # outside a Slurm job noise_test's n_jobs is 1: the first test
    cfg = compose_config(["experiment=noise_test", "hydra/launcher=slurm"], with_hydra=True)
    cpus = cfg.hydra.launcher.cpus_per_task
    with open_dict(cfg):
        del cfg["hydra"]  # as a job's config (and compose without the Hydra node) has it
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", str(cpus))  # read when n_jobs is read
    assert cfg.n_jobs == cpus and isinstance(cfg.n_jobs, int)
    validate_config(cfg)
    assert compose_config(["experiment=noise_test", "n_jobs=1"]).n_jobs == 1
    assert compose_config(["experiment=headline"]).n_jobs == -1


@pytest.mark.parametrize("name", ["classifier_accuracy", "model_comparison", "noise_test",
                                  "regularisation"])
def test_the_report_runs_use_two_cpus_here_and_their_allocation_under_slurm(name, monkeypatch):
    """The report's repeated runs set n_jobs 2 for this 2-core machine, but a Slurm job
    (SLURM_CPUS_PER_TASK) gets its allocation, not 2."""
    monkeypatch.delenv("SLURM_CPUS_PER_TASK", raising=False)
    cfg = compose_config([f"experiment=report/{name}"])
    assert cfg.n_jobs == 2
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "6")  # oc.env reads it when n_jobs is read
    assert cfg.n_jobs == 6


def test_enum_fields_compose_override_and_convert_like_their_strings():
    import json

    from omegaconf import OmegaConf

    from hsmm_study.config import Approach, ModelComparisonConfig, RegScale

    cfg = compose_config(["experiment=model_comparison", "model.reg_scale=absolute",
                          "experiment.approaches=[hsmm,hmm]"])
    assert cfg.model.reg_scale is RegScale.absolute and cfg.model.reg_scale == "absolute"
    assert list(cfg.experiment.approaches) == ["hsmm", "hmm"]
    plain = OmegaConf.to_container(cfg, resolve=True)
    assert json.dumps(plain["experiment"]["approaches"]) == '["hsmm", "hmm"]'
    assert json.dumps(plain["model"]["reg_scale"]) == '"absolute"'
    experiment = OmegaConf.to_object(cfg.experiment)
    assert isinstance(experiment, ModelComparisonConfig)
    assert experiment.approaches == [Approach.hsmm, Approach.hmm]


@pytest.mark.slow
def test_validate_config_checks_every_schema_typed_node():
    from hsmm_study.config_rules import validate_config

    validate_config(compose_config([]))
    for overrides, message in [
        (["dataset.train_fraction=0"], "config key dataset.train_fraction must be in (0, 1]"),
        (["experiment=pepper_trials", "sim.lateral=2"],
         "config key sim.lateral must be in [-1, 1] m, found 2.0"),
        (["experiment=study_analysis", "study.alpha=1"],
         "config key study.alpha must be in (0, 1), found 1.0"),
        (["features.n_steps=1"], "config key features.n_steps must be >= 2, found 1"),
    ]:
        with pytest.raises(ValueError, match=re.escape(message)):
            validate_config(compose_config(overrides))
