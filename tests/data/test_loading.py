import dataclasses
from pathlib import Path

import pytest
from hydra import compose
from omegaconf import OmegaConf

from hsmm_study.config import CONF_DIR
from hsmm_study.data import (
    NuisiDatasetConfig,
    SyntheticDatasetConfig,
    TidyDatasetConfig,
    load_dataset,
)
from hsmm_study.data.loading import as_dataset_config, split_unlabelled
from hsmm_study.data.registry import dataset_entries, dataset_entry
from hsmm_study.data.synthetic import generate_synthetic
from hsmm_study.data.tidy import write_tidy
from tests.conftest import shared_path
from tests.runs import hydra_context

CONF = CONF_DIR / "dataset"
YAMLS = sorted(p.stem for p in CONF.glob("*.yaml"))


def composed_datasets(names) -> dict:
    """``cfg.dataset`` of ``hsmm-study dataset=<name>`` for each name (Hydra's public API)."""
    with hydra_context():
        return {n: compose("config", overrides=[f"dataset={n}"]).dataset for n in names}


def test_every_package_dataset_has_its_yaml():
    package = sorted(e.name for e in dataset_entries()
                     if e.schema.__module__.startswith("hsmm_study.data."))
    assert package == YAMLS


@pytest.mark.parametrize("name", YAMLS)
def test_yaml_is_its_schema_plus_the_values_that_differ(name):
    """Each conf/dataset YAML types itself with its schema and lists only the values that
    differ from the schema's defaults; composed, the dataset node is the schema's defaults
    updated by those values, typed by the schema."""
    yaml = OmegaConf.load(CONF / f"{name}.yaml")
    assert list(yaml.defaults) == [f"/schema/dataset/{name}@_here_", "_self_"]
    own = OmegaConf.masked_copy(yaml, [k for k in yaml if k != "defaults"])
    schema = OmegaConf.structured(dataset_entry(name).schema)
    assert own.name == name == schema.name
    same = [k for k in own if k != "name" and OmegaConf.select(schema, k) == own[k]]
    assert not same, f"{name}.yaml repeats the schema's defaults of {same}"
    composed = composed_datasets([name])[name]
    assert OmegaConf.get_type(composed) is dataset_entry(name).schema
    expected = OmegaConf.merge(schema, own)
    assert OmegaConf.to_container(composed) == OmegaConf.to_container(expected)
    assert list(composed) == list(expected)  # the schema's key order


def test_docs_list_the_tidy_keys_and_defaults_of_the_schema():
    """docs/data.md's block of the tidy keys: the schema's keys, defaults and ??? (required)."""
    text = (CONF_DIR.parent / "docs" / "data.md").read_text(encoding="utf-8")
    start = text.index("```yaml\n# The keys of dataset=tidy") + len("```yaml\n")
    block = text[start:text.index("```", start)]
    documented = OmegaConf.to_container(OmegaConf.create(block))
    assert documented == OmegaConf.to_container(OmegaConf.structured(TidyDatasetConfig))
    assert documented["rate_hz"] == "???"


def test_misspelt_dataset_key_fails_at_composition():
    from hydra.errors import ConfigCompositionException

    with hydra_context():
        with pytest.raises(ConfigCompositionException, match="dataset.rott"):
            compose("config", overrides=["dataset=nuisi", "dataset.rott=1"])
        with pytest.raises(ConfigCompositionException, match="dataset.max_jump"):
            compose("config", overrides=["dataset=nuisi", "dataset.max_jump=far"])


def test_synthetic_from_dataclass_dictconfig_and_mapping():
    a = load_dataset(SyntheticDatasetConfig(n_demos_per_interaction=2, seed=3))
    b = load_dataset(
        OmegaConf.create({"name": "synthetic", "n_demos_per_interaction": 2, "seed": 3})
    )
    c = load_dataset({"name": "synthetic", "n_demos_per_interaction": 2, "seed": 3})
    assert len(a) == len(b) == len(c) == 8
    assert all((x.leader == y.leader).all() for x, y in zip(a, c, strict=True))
    assert a.split("train") and a.split("test")


def test_default_config_is_synthetic_and_loads():
    config = composed_datasets(["synthetic"])["synthetic"]
    dataset = load_dataset(config)
    assert dataset.name == "synthetic"
    assert len(dataset) == 4 * config.n_demos_per_interaction
    # More training demos per interaction than the reference's batch of 15, so that
    # repeated random batches differ.
    assert min(dataset.split("train").counts().values()) > 15


def test_config_errors():
    with pytest.raises(ValueError, match="unknown dataset 'nusi'"):
        load_dataset({"name": "nusi"})
    with pytest.raises(ValueError, match="n_demo"):
        load_dataset({"name": "synthetic", "n_demo": 3})
    with pytest.raises(ValueError, match=r"needs values for \['leader', 'path', 'rate_hz'\]"):
        load_dataset({"name": "tidy"})
    with pytest.raises(TypeError, match="dataclass, DictConfig or mapping"):
        load_dataset("synthetic")
    with pytest.raises(ValueError, match=r"config key dataset\.train_fraction must be in "
                                         r"\(0, 1\], found 1\.5"):
        load_dataset({"name": "synthetic", "train_fraction": 1.5})


def test_wrong_path_names_path_and_expected_files(tmp_path):
    with pytest.raises(ValueError, match=rf"{tmp_path}/traj_data\.npz does not exist; expected"):
        load_dataset(NuisiDatasetConfig(root=str(tmp_path)))
    with pytest.raises(ValueError, match=r"Rocket_p1\.txt does not exist; expected raw Nuitrack"):
        load_dataset({"name": "nuisi_raw", "root": str(tmp_path)})
    with pytest.raises(ValueError, match=r"does not exist; expected p1/ACTION_s1_TRIAL\.csv"):
        load_dataset({"name": "buetepage_hh", "root": str(tmp_path / "hh"), "rate_hz": 120.0})
    with pytest.raises(
        ValueError, match=r"traj_data\.npz does not exist; expected the Bütepage file"
    ):
        load_dataset({"name": "buetepage_hr", "root": str(tmp_path)})


def test_tidy_via_config_assigns_missing_splits(tmp_path):
    source = generate_synthetic(5, random_state=1)
    unsplit = source.with_demos(d.replace(split=None) for d in source)
    path = write_tidy(unsplit, tmp_path / "own.csv")
    header = path.read_text().split("\n", 1)[0].split(",")
    cfg = TidyDatasetConfig(
        path=str(path),
        leader=[c for c in header if c.startswith("leader_")],
        follower=[c for c in header if c.startswith("follower_")],
        rate_hz=30.0,
    )
    dataset = load_dataset(cfg)
    assert [d.split for d in dataset] == [d.split for d in source]
    raw = load_dataset(dataclasses.replace(cfg, split_unlabelled=False))
    assert {d.split for d in raw} == {None}
    assert split_unlabelled(dataset) is dataset


@pytest.mark.slow
def test_real_dataset_configs_from_yaml(monkeypatch):
    shared_path("nuisi", "traj_data.npz")
    shared_path("buetepage_hr", "traj_data.npz")
    monkeypatch.chdir(Path(__file__).resolve().parents[2])  # relative defaults: the repo root
    composed = composed_datasets(["nuisi", "nuisi_raw", "buetepage_hr"])
    nuisi, raw, hr = (load_dataset(cfg) for cfg in composed.values())
    assert (len(nuisi), len(raw), len(hr)) == (44, 12, 41)
    filtered = load_dataset(as_dataset_config({"name": "nuisi", "filter_glitches": True}))
    assert len(filtered) == 44


def test_public_api_exports_what_a_notebook_needs():
    import hsmm_study.data as data

    needed = {"load_dataset", "generate_synthetic", "read_nuisi_npz", "read_nuitrack_raw",
              "read_buetepage_hr", "read_buetepage_hh", "read_tidy", "Dataset",
              "Demonstration", "register_dataset", "DatasetEntry"}
    assert needed <= set(data.__all__)
    assert all(getattr(data, name) is not None for name in data.__all__)
    assert data.load_dataset({"name": "synthetic", "n_demos_per_interaction": 1}).name == \
        "synthetic"
