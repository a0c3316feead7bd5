"""The dataset registry: one :class:`DatasetEntry` per ``dataset=`` option.

An entry holds what the package needs of one dataset: its config schema, its reader
(config -> :class:`~hsmm_study.data.core.Dataset`), the files it reads (what a run's
manifest fingerprints), a description for the report and the unit of its follower.
:func:`hsmm_study.data.loading.load_dataset` and ``dataset_files`` look the entry up by
the config's ``name``.

Where entries come from: a module of ``hsmm_study.data`` that assigns a top-level
``DATASETS`` (a tuple of entries, beside the schema and reader they name) is found here by
that assignment and imported on first use; nothing else lists the package's datasets. The
modules are found by their text rather than by importing every module of the package,
because several (features, retarget) load numba and pandas, which the console script must
not pay for at start-up. A user (or a test) adds a dataset with :func:`register_dataset`.

Every entry's schema is stored in Hydra's ConfigStore as ``schema/dataset/<name>``, so a
``conf/dataset/<name>.yaml`` types itself with ``- /schema/dataset/<name>@_here_`` and a
misspelt key fails at composition.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import pkgutil
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The ConfigStore group of the dataset schemas (hidden from ``dataset=`` choices).
SCHEMA_GROUP = "schema/dataset"
#: How a module of ``hsmm_study.data`` says it defines datasets: a top-level ``DATASETS =``.
_DEFINES_DATASETS = re.compile(r"^DATASETS\s*(:[^=]*)?=", re.MULTILINE)


def no_files(cfg: Any) -> list[Path]:
    """The input files of a dataset that reads none (generated data)."""
    return []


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
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"dataset name must be an identifier, found {self.name!r}")
        if not (isinstance(self.schema, type) and dataclasses.is_dataclass(self.schema)):
            raise TypeError(f"dataset {self.name!r}: schema must be a dataclass, found "
                            f"{self.schema!r}")
        names = {f.name: f for f in dataclasses.fields(self.schema)}
        if "name" not in names or names["name"].default != self.name:
            raise ValueError(f"dataset {self.name!r}: its schema {self.schema.__name__} needs "
                             f"a field name: str = {self.name!r}")
        for what in ("load", "input_files"):
            if not callable(getattr(self, what)):
                raise TypeError(f"dataset {self.name!r}: {what} must be callable")


_ENTRIES: dict[str, DatasetEntry] = {}
_discovered = False


def _add(entry: DatasetEntry) -> None:
    if not isinstance(entry, DatasetEntry):
        raise TypeError(f"register_dataset needs a DatasetEntry, found {type(entry).__name__}")
    known = _ENTRIES.get(entry.name)
    if known is not None and known != entry:
        raise ValueError(f"dataset {entry.name!r} is already registered (schema "
                         f"{known.schema.__module__}.{known.schema.__name__})")
    _ENTRIES[entry.name] = entry


def _discover() -> None:
    """Register the entries of every module of ``hsmm_study.data`` that defines ``DATASETS``."""
    global _discovered
    if _discovered:
        return
    package = importlib.import_module("hsmm_study.data")
    for info in pkgutil.iter_modules(package.__path__, f"{package.__name__}."):
        spec = importlib.util.find_spec(info.name)
        source = spec.loader.get_source(info.name) if spec and spec.loader else None
        if source and _DEFINES_DATASETS.search(source):
            for entry in importlib.import_module(info.name).DATASETS:
                _add(entry)
    _discovered = True


def register_dataset(entry: DatasetEntry) -> DatasetEntry:
    """Add ``entry`` to the registry and its schema to Hydra's ConfigStore; returned as is.

    Registering the same entry again is a no-op; another entry under a known name is a
    ValueError.
    """
    _discover()
    _add(entry)
    _store_schema(entry)
    return entry


def dataset_entries() -> tuple[DatasetEntry, ...]:
    """Every registered dataset."""
    _discover()
    return tuple(_ENTRIES.values())


def dataset_entry(name: Any) -> DatasetEntry:
    """The entry called ``name``; ValueError naming the known ones."""
    _discover()
    if name not in _ENTRIES:
        raise ValueError(f"unknown dataset name {name!r}; expected one of {sorted(_ENTRIES)}")
    return _ENTRIES[name]


def _store_schema(entry: DatasetEntry) -> None:
    from hydra.core.config_store import ConfigStore  # Hydra only where configs are composed

    ConfigStore.instance().store(group=SCHEMA_GROUP, name=entry.name, node=entry.schema)


def register_dataset_schemas() -> None:
    """Store every dataset's schema in Hydra's ConfigStore as ``schema/dataset/<name>``."""
    for entry in dataset_entries():
        _store_schema(entry)
