"""A toy dataset added the way docs/data.md ("Adding a dataset") says, through public means
only: a schema, a reader and a ``DatasetEntry`` defined here (in a package they would be
one reader module), ``register_dataset``, and a ``dataset/toy.yaml`` in a config folder of
its own that Hydra finds through ``hydra.searchpath``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hydra import compose
from hydra.errors import ConfigCompositionException
from omegaconf import MISSING

from hsmm_study.config_rules import rule
from hsmm_study.data import (
    Dataset,
    DatasetEntry,
    DatasetSchema,
    Demonstration,
    NuisiDatasetConfig,
    load_dataset,
    register_dataset,
)
from hsmm_study.data.core import check_min_length
from hsmm_study.data.loading import dataset_files, dataset_units
from tests.runs import hydra_context

WRIST = ("right_wrist_x", "right_wrist_y", "right_wrist_z")


@dataclass
class ToyDatasetConfig(DatasetSchema):
    """Handshakes in one ``.npy`` file (n_demos, T, 6): leader wrist xyz, follower wrist xyz."""

    name: str = "toy"
    path: str = MISSING
    rate_hz: float = rule(25.0, above=0)
    n_train: int = rule(4, at_least=1)


def read_toy(cfg: ToyDatasetConfig) -> Dataset:
    frames = np.load(cfg.path)
    demos = tuple(
        Demonstration(leader=f[:, :3], follower=f[:, 3:], interaction="handshake",
                      split="train" if i < cfg.n_train else "test", rate_hz=cfg.rate_hz,
                      source_id=f"toy-{i}", leader_columns=WRIST, follower_columns=WRIST)
        for i, f in enumerate(frames))
    check_min_length(demos, cfg.min_length, cfg.path)
    return Dataset("toy", demos, cfg.rate_hz, {"path": cfg.path})


TOY = DatasetEntry("toy", ToyDatasetConfig, read_toy, lambda cfg: [Path(cfg.path)],
                   "toy handshakes of the dataset recipe's test", units="m")
TOY_YAML = """\
# A toy dataset (tests/data/test_toy_dataset.py). Keys: its ToyDatasetConfig.
defaults:
  - /schema/dataset/toy@_here_
  - _self_

name: toy
rate_hz: 20.0
"""


def toy_frames(n_demos: int = 6, n_frames: int = 40, seed: int = 0) -> np.ndarray:
    """Reach, shake, retract: a smooth wrist path per demo, the follower two frames late."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n_frames)
    out = []
    for _ in range(n_demos):
        reach = np.sin(np.pi * t) * rng.uniform(0.25, 0.35)
        shake = 0.05 * np.sin(6 * np.pi * t) * (t > 0.3) * (t < 0.7)
        leader = np.column_stack([reach, 0.1 * t, 1.0 + shake])
        follower = np.roll(leader, 2, axis=0) * [1.0, -1.0, 1.0]
        out.append(np.hstack([leader, follower]) + rng.normal(0.0, 1e-3, (n_frames, 6)))
    return np.stack(out)


@pytest.fixture
def toy(tmp_path):
    """The registered toy entry, its data file and the folder holding ``dataset/toy.yaml``."""
    register_dataset(TOY)
    path = tmp_path / "toy.npy"
    np.save(path, toy_frames())
    extra = tmp_path / "conf_extra"
    (extra / "dataset").mkdir(parents=True)
    (extra / "dataset" / "toy.yaml").write_text(TOY_YAML)
    return path, extra


def compose_toy(extra: Path, *overrides: str):
    with hydra_context():
        return compose("config", overrides=[f"hydra.searchpath=[file://{extra}]",
                                            "dataset=toy", *overrides])


def test_toy_dataset_composes_and_loads_by_name(toy):
    path, extra = toy
    cfg = compose_toy(extra, f"dataset.path={path}")
    assert dict(cfg.dataset) == {"name": "toy", "min_length": 2, "path": str(path),
                                 "rate_hz": 20.0, "n_train": 4}
    dataset = load_dataset(cfg.dataset)
    frames = np.load(path)
    assert [d.source_id for d in dataset] == [f"toy-{i}" for i in range(len(frames))]
    assert [d.split for d in dataset] == ["train"] * 4 + ["test"] * 2
    np.testing.assert_array_equal(np.stack([d.follower for d in dataset]), frames[..., 3:])
    assert {d.rate_hz for d in dataset} == {20.0}  # the YAML's value over the schema's
    assert dataset_files(cfg.dataset) == [path]
    assert dataset_units(cfg.dataset) == "m"


def test_toy_dataset_misspelt_or_missing_key(toy):
    path, extra = toy
    with pytest.raises(ConfigCompositionException, match="dataset.pathh"):
        compose_toy(extra, f"dataset.pathh={path}")
    with pytest.raises(ConfigCompositionException, match="dataset.n_train"):
        compose_toy(extra, f"dataset.path={path}", "dataset.n_train=many")
    # values the reader refuses, set on one composed config (what an override would set)
    dataset = compose_toy(extra).dataset
    with pytest.raises(ValueError, match=r"dataset config 'toy' needs values for \['path'\]"):
        load_dataset(dataset)
    dataset.path, n_train = str(path), dataset.n_train
    dataset.n_train = 0
    with pytest.raises(ValueError, match=r"config key dataset\.n_train must be >= 1, found 0"):
        load_dataset(dataset)
    dataset.n_train = n_train
    # min_length comes with DatasetSchema: the toy's demos have fewer frames than 10**6
    dataset.min_length = 1_000_000
    with pytest.raises(ValueError, match=r"toy-0.*min_length=1000000"):
        load_dataset(dataset)


def test_registering_another_entry_under_a_known_name_fails():
    register_dataset(TOY)  # the same entry again: a no-op
    with pytest.raises(ValueError, match="dataset 'toy' is already registered"):
        register_dataset(DatasetEntry("toy", ToyDatasetConfig, read_toy))
    with pytest.raises(ValueError, match="dataset 'nuisi' is already registered"):
        register_dataset(DatasetEntry("nuisi", NuisiDatasetConfig, read_toy))
    with pytest.raises(ValueError, match=r"schema ToyDatasetConfig needs a field name: str = "
                                         r"'other'"):
        DatasetEntry("other", ToyDatasetConfig, read_toy)


@pytest.mark.slow
def test_an_experiment_runs_on_the_toy_dataset(toy, tmp_path):
    from hsmm_study.experiments.jobs import run_job

    path, extra = toy
    cfg = compose_toy(extra, f"dataset.path={path}", "experiment=model_inspection",
                      "repeats=1", "n_jobs=1")
    results = run_job(cfg, tmp_path / "run")
    assert set(results["dataset"]) == {"toy"}
    assert set(results["interaction"]) == {"handshake"}
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert str(path) in json.dumps(manifest["inputs"])
    assert (tmp_path / "run" / "transition_matrix.csv").is_file()

    from hsmm_study.report.build import build_report

    build_report(tmp_path, tmp_path / "report")
    markdown = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert TOY.description in markdown  # the data-source table names the toy dataset
