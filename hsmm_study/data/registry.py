"""The dataset registry: one :class:`DatasetEntry` per ``dataset=`` option.

An entry holds what the package needs of one dataset: its config schema, its reader
(config -> :class:`~hsmm_study.data.core.Dataset`), the files it reads (what a run's
manifest fingerprints), a description for the report and the unit of its follower.
:func:`hsmm_study.data.loading.load_dataset` and ``dataset_files`` look the entry up by
the config's ``name``.

Where entries come from: a module of ``hsmm_study.data`` that assigns a top-level
``DATASETS`` (a tuple of entries, beside the schema and reader they name), found and
imported on first use by the package's one registry mechanism (:mod:`hsmm_study.registry`);
nothing else lists the package's datasets. A user (or a test) adds a dataset with
:func:`register_dataset`.

Every entry's schema is stored in Hydra's ConfigStore as ``schema/dataset/<name>``, so a
``conf/dataset/<name>.yaml`` types itself with ``- /schema/dataset/<name>@_here_`` and a
misspelt key fails at composition.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import MISSING

from hsmm_study.config_rules import rule
from hsmm_study.registry import Registry, check_named_entry

#: The ConfigStore group of the dataset schemas (hidden from ``dataset=`` choices).
SCHEMA_GROUP = "schema/dataset"


def no_files(cfg: Any) -> list[Path]:
    """The input files of a dataset that reads none (generated data)."""
    return []


@dataclass
class DatasetSchema:
    """The keys every dataset's schema has, first: its ``name`` and ``min_length``, the
    fewest frames a demonstration may have (a shorter one is an error naming it). A
    dataset's schema derives from it and sets its own ``name`` (a field set again keeps
    its place)."""

    name: str = MISSING
    min_length: int = rule(2, at_least=1)


@dataclass
class GlitchFilterKeys:
    """The glitch filter's keys (:func:`hsmm_study.data.features.filter_glitches`): drop
    wrist jumps over ``max_jump`` metres between frames when ``filter_glitches``."""

    filter_glitches: bool = False
    max_jump: float = rule(0.2, above=0)


@dataclass(frozen=True)
class DatasetEntry:
    """One dataset: ``name`` (the ``dataset=`` option and the config's ``name`` key),
    ``schema`` (its config dataclass), ``load(cfg) -> Dataset`` and ``input_files(cfg) ->
    list[Path]`` (``cfg`` an instance of ``schema``, validated), ``description`` (a phrase
    for the report: the data's origin and where it lies) and ``units`` (the unit of the
    follower's columns, the values the models predict: ``"m"`` for positions, ``"rad"``
    for joint angles)."""

    name: str
    schema: type
    load: Callable[[Any], Any]
    input_files: Callable[[Any], list[Path]] = no_files
    description: str = ""
    units: str = "m"

    def __post_init__(self) -> None:
        check_named_entry("dataset", self.name, self.schema, {
            "load": (self.load, True), "input_files": (self.input_files, True)})
        names = {f.name: f for f in dataclasses.fields(self.schema)}
        if "name" not in names or names["name"].default != self.name:
            raise ValueError(f"dataset {self.name!r}: its schema {self.schema.__name__} needs "
                             f"a field name: str = {self.name!r}")


def _store_schema(entry: DatasetEntry, registered: dict | None = None) -> None:
    from hydra.core.config_store import ConfigStore  # Hydra only where configs are composed

    ConfigStore.instance().store(group=SCHEMA_GROUP, name=entry.name, node=entry.schema)


#: The package's datasets: every module of ``hsmm_study.data`` that assigns ``DATASETS``.
DATASET_REGISTRY = Registry("dataset", DatasetEntry, "hsmm_study.data", "DATASETS",
                    on_register=_store_schema)


def register_dataset(entry: DatasetEntry) -> DatasetEntry:
    """Add ``entry`` to the registry and its schema to Hydra's ConfigStore; returned as is.

    Registering the same entry again is a no-op; another entry under a known name is a
    ValueError.
    """
    DATASET_REGISTRY.all()  # the package's own first, so that a clash with one is caught
    return DATASET_REGISTRY.register(entry)


def dataset_entries() -> tuple[DatasetEntry, ...]:
    """Every registered dataset."""
    return tuple(DATASET_REGISTRY.all().values())


def dataset_entry(name: Any) -> DatasetEntry:
    """The entry called ``name``; ValueError naming the known ones."""
    return DATASET_REGISTRY.get(name)


def register_dataset_schemas() -> None:
    """Store every dataset's schema in Hydra's ConfigStore as ``schema/dataset/<name>``."""
    for entry in dataset_entries():
        _store_schema(entry)
