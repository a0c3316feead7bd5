"""``load_dataset(cfg)``: one entry point for every ``dataset=`` config.

The dataset is the registry's entry named by ``cfg.name`` (:mod:`hsmm_study.data.registry`).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from hsmm_study.config_rules import validate_config
from hsmm_study.data.core import Dataset
from hsmm_study.data.features import split_per_interaction
from hsmm_study.data.registry import dataset_entries, dataset_entry

logger = logging.getLogger(__name__)


def as_dataset_config(cfg: Any):
    """The structured config (dataclass) of ``cfg``: a dataclass, DictConfig or mapping.

    Keys are checked against the schema of ``cfg.name``: an unknown key, a missing
    mandatory value, a wrong type or a value outside its field's rule
    (:func:`hsmm_study.config_rules.validate_config`) is a ValueError naming it.
    """
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        if type(cfg) not in {entry.schema for entry in dataset_entries()}:
            raise TypeError(f"unknown dataset config class {type(cfg).__name__}")
        cfg = OmegaConf.structured(cfg)
    elif not isinstance(cfg, DictConfig | Mapping):
        raise TypeError(
            f"dataset config must be a dataclass, DictConfig or mapping, found {type(cfg).__name__}"
        )
    name = cfg.get("name")
    schema = dataset_entry(name).schema
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), cfg)
        missing = sorted(OmegaConf.missing_keys(merged))
        if missing:
            raise ValueError(f"dataset config {name!r} needs values for {missing}")
        validate_config(merged, "dataset")
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as error:
        raise ValueError(f"invalid dataset config {name!r}: {error}") from error


def split_unlabelled(dataset: Dataset, train_fraction: float = 0.8) -> Dataset:
    """Give demonstrations without a split the per-interaction first-80 % split (logged)."""
    unlabelled = [d for d in dataset if d.split is None]
    if not unlabelled:
        return dataset
    train, test = split_per_interaction(unlabelled, train_fraction)
    assigned = {d.source_id: d for d in (*train, *test)}
    logger.info(
        "%s: %d demonstrations had no split; assigned %d train / %d test (first %.0f %% per "
        "interaction)",
        dataset.name,
        len(unlabelled),
        len(train),
        len(test),
        100 * train_fraction,
    )
    return dataset.with_demos(assigned.get(d.source_id, d) if d.split is None else d
                              for d in dataset)  # fmt: skip


def dataset_files(cfg: Any) -> list[Path]:
    """The input files ``load_dataset(cfg)`` reads, as configured (none for synthetic data).

    What a run's manifest fingerprints, so that resume notices changed data.
    """
    cfg = as_dataset_config(cfg)
    return list(dataset_entry(cfg.name).input_files(cfg))


def dataset_units(cfg: Any) -> str:
    """The unit of the follower's columns: the config's ``units`` where its schema has the
    key (tidy files), else the dataset entry's."""
    cfg = as_dataset_config(cfg)
    return getattr(cfg, "units", None) or dataset_entry(cfg.name).units


def load_dataset(cfg: Any) -> Dataset:
    """Load the dataset described by ``cfg`` (a schema of :mod:`hsmm_study.data.registry`'s
    entries, a DictConfig or a mapping with its ``name``)."""
    cfg = as_dataset_config(cfg)
    dataset = dataset_entry(cfg.name).load(cfg)
    logger.info("loaded dataset %s: %d demonstrations", dataset.name, len(dataset))
    return dataset
