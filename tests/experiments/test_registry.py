"""The experiment registry: one entry per experiment, found without a list to edit."""

from __future__ import annotations

import importlib
import subprocess
import sys
from dataclasses import dataclass

import pandas as pd
import pytest
from hydra.core.config_store import ConfigStore
from hydra.errors import MissingConfigException

from hsmm_study.config import CONF_DIR, EXPERIMENT_SCHEMAS, GROUP_EXPERIMENTS
from hsmm_study.experiments import jobs
from hsmm_study.experiments.registry import (
    Experiment,
    experiment,
    experiments,
    register_experiment,
)
from tests.runs import compose_config

#: Experiment YAMLs that are no experiment of their own (a saved sweep of another one).
SWEEPS = {"state_sweep"}


def test_every_experiment_module_is_found_with_its_yaml():
    yamls = {p.stem for p in (CONF_DIR / "experiment").glob("*.yaml")} - SWEEPS
    package = {n for n, e in experiments().items()
               if e.run.__module__.startswith("hsmm_study.")}
    assert package == yamls


def test_a_package_experiment_is_defined_in_the_module_of_its_name():
    """What lets ``experiment(name)`` import only that module."""
    for name, entry in experiments().items():
        if entry.run.__module__.startswith("hsmm_study."):
            module = importlib.import_module(entry.run.__module__)
            assert module.EXPERIMENT is entry
            assert entry.run.__module__ == f"hsmm_study.experiments.{name}"


def test_one_experiment_is_found_without_importing_the_others():
    # the headline (which runs other experiments) is the cheapest module to import: the
    # child's imports are most of this test's CPU
    code = ("import sys; from hsmm_study.experiments.registry import experiment; "
            "experiment('headline'); "
            "print(sorted(m for m in sys.modules if m.startswith('hsmm_study.experiments.')))")
    shown = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout
    assert "'hsmm_study.experiments.headline'" in shown
    others = [name for name in experiments() if name != "headline"]
    assert "model_inspection" in others and "study_analysis" in others
    assert not [name for name in others if f"'hsmm_study.experiments.{name}'" in shown]


@pytest.mark.parametrize("name", sorted(EXPERIMENT_SCHEMAS) + sorted(GROUP_EXPERIMENTS))
def test_each_entry_names_the_schema_stored_at_start_up(name):
    entry = experiment(name)
    if name in GROUP_EXPERIMENTS:
        assert (entry.group, entry.schema) == GROUP_EXPERIMENTS[name]
        # the group's node stored for it (what its experiment file composes: test_config)
        stored = ConfigStore.instance().repo["schema"][entry.group][f"{name}.yaml"]
        assert stored.node._metadata.object_type is entry.schema
    else:
        assert entry.group is None and entry.schema is EXPERIMENT_SCHEMAS[name]
    repo = ConfigStore.instance().repo["schema"]["experiment"]
    assert f"{name}.yaml" in repo


def test_schemas_are_no_choice_of_the_experiment_group():
    with pytest.raises(MissingConfigException):
        compose_config(["experiment=model_comparison_schema"])


def test_declared_files_are_file_names():
    for name, entry in experiments().items():
        for file in (*entry.tables, *entry.figures):
            assert "/" not in file and file.endswith((".csv", ".png")), (name, file)


def test_an_unknown_experiment_names_the_registered_ones():
    with pytest.raises(ValueError,
                       match="unknown experiment 'nope'; expected one of .*'model_comparison'"):
        experiment("nope")


def test_register_refuses_a_second_entry_of_a_name_and_a_non_entry():
    known = experiment("model_comparison")
    assert register_experiment(known) is known  # the same entry again: a no-op
    other = Experiment(name="model_comparison", schema=known.schema, run=lambda cfg, out: None)
    with pytest.raises(ValueError, match="'model_comparison' is already registered"):
        register_experiment(other)
    with pytest.raises(TypeError, match="must be Experiment objects, found dict"):
        register_experiment({"name": "x"})


@dataclass
class _Settings:
    name: str = "plain"


def test_an_entry_names_what_is_wrong_with_it():
    with pytest.raises(ValueError, match="name must be an identifier, found 'a-b'"):
        Experiment(name="a-b", schema=_Settings, run=print)
    with pytest.raises(TypeError, match="'plain': schema must be a dataclass, found <class"):
        Experiment(name="plain", schema=dict, run=print)
    with pytest.raises(TypeError, match="'plain': run must be callable, found None"):
        Experiment(name="plain", schema=_Settings, run=None)
    with pytest.raises(TypeError, match="'plain': summary must be callable, found 'x'"):
        Experiment(name="plain", schema=_Settings, run=print, summary="x")
    with pytest.raises(TypeError, match=r"tables must be a tuple of file names, found \['a.csv'\]"):
        Experiment(name="plain", schema=_Settings, run=print, tables=["a.csv"])


def test_summary_table_uses_the_entry_summary_or_the_mean_per_metric():
    results = pd.DataFrame({"metric": ["m", "m", "n"], "value": [1.0, 3.0, 5.0]})
    plain = Experiment(name="plain", schema=_Settings, run=lambda cfg, out: results)
    table = jobs.summary_table(plain, results)
    assert table["mean"].tolist() == [2.0, 5.0] and table["count"].tolist() == [2, 1]
    own = Experiment(name="own", schema=_Settings, run=plain.run, summary=lambda r, unit: r.head(1))
    assert jobs.summary_table(own, results).equals(results.head(1))


def test_every_summary_and_headline_takes_the_unit_second():
    """The CLI calls summary(results, unit) and the headline job headline(results, unit):
    every registered experiment's callables name ``unit`` as their second parameter (a
    reused function with another second parameter would get the unit there)."""
    import inspect

    from hsmm_study.experiments.registry import experiments

    for name, entry in experiments().items():
        for what in ("summary", "headline"):
            fn = getattr(entry, what)
            if fn is not None:
                params = list(inspect.signature(fn).parameters)
                assert params[1:2] == ["unit"], (name, what, params)
