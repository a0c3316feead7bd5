"""The experiment registry: one :class:`Experiment` entry per experiment.

Each experiment module of this package ends with ``EXPERIMENT = Experiment(...)``: its
schema, its callables and the names of the files it writes (module constants that the
report imports). :func:`experiments` finds every module of ``hsmm_study.experiments`` that
defines one (no list to edit); plugins and tests add theirs with :func:`register_experiment`.
This module is light: it imports no experiment until one is asked for (:func:`experiment`
imports only the module of that name, :func:`experiments` all of them).
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hsmm_study.experiments as package
from hsmm_study.config import store_experiment_schema


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One experiment: what runs it and what it writes.

    ``schema`` is the dataclass of its ``experiment`` node or, when ``group`` is set, of the
    config group ``group`` that holds its settings (its ``experiment`` node then holds only
    the name). ``run(cfg, output_dir) -> DataFrame`` writes its tables and figures into
    ``output_dir`` and returns the tidy results; ``summary(results) -> DataFrame`` is what the
    CLI prints (default: mean/SD/count per model and metric); ``headline(results) ->
    list[dict]`` its rows in the headline job; ``input_files(cfg) -> list[Path]`` the files it
    reads besides the dataset's (fingerprinted in the manifest). ``tables``/``figures``: the
    file names it writes into its folder (a figure also as PDF; ``{...}`` in a name stands for
    a part it fills in, e.g. ``placement_{metric}.png``); ``repeated``: its ``repeats`` draw
    random training batches.
    """

    name: str
    schema: type
    run: Callable[..., Any]
    summary: Callable[..., Any] | None = None
    headline: Callable[..., Any] | None = None
    input_files: Callable[..., list[Path]] | None = None
    tables: tuple[str, ...] = ()
    figures: tuple[str, ...] = ()
    repeated: bool = False
    group: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"experiment name must be an identifier, found {self.name!r}")
        if not (isinstance(self.schema, type) and dataclasses.is_dataclass(self.schema)):
            raise TypeError(f"experiment {self.name!r}: schema must be a dataclass, found "
                            f"{self.schema!r}")
        for what in ("run", "summary", "headline", "input_files"):
            value = getattr(self, what)
            if not (callable(value) or (value is None and what != "run")):
                raise TypeError(f"experiment {self.name!r}: {what} must be callable, found "
                                f"{value!r}")
        for what in ("tables", "figures"):
            files = getattr(self, what)
            if not (isinstance(files, tuple) and all(isinstance(f, str) for f in files)):
                raise TypeError(f"experiment {self.name!r}: {what} must be a tuple of file "
                                f"names, found {files!r}")


_REGISTERED: dict[str, Experiment] = {}
_DISCOVERED = False


def register_experiment(entry: Experiment) -> Experiment:
    """Add ``entry`` to the registry and its schemas to Hydra's ConfigStore; returns it.

    Registering the same entry again is a no-op; another entry of a registered name is a
    ``ValueError``."""
    if not isinstance(entry, Experiment):
        raise TypeError(f"register_experiment expects an Experiment, found {type(entry).__name__}")
    known = _REGISTERED.get(entry.name)
    if known is not None and known != entry:
        raise ValueError(f"experiment {entry.name!r} is already registered (by "
                         f"{getattr(known.run, '__module__', '?')})")
    _REGISTERED[entry.name] = entry
    store_experiment_schema(entry.name, entry.schema, entry.group)
    return entry


def unregister_experiment(name: str) -> None:
    """Remove experiment ``name`` from the registry (e.g. a test's); its stored schema stays,
    unused. ``ValueError`` when no experiment of that name is registered."""
    if _REGISTERED.pop(name, None) is None:
        raise ValueError(f"no experiment {name!r} is registered; registered: "
                         f"{sorted(_REGISTERED)}")


def _register_module(module_name: str) -> None:
    entry = vars(importlib.import_module(module_name)).get("EXPERIMENT")
    if isinstance(entry, Experiment):
        register_experiment(entry)


def _package_modules() -> dict[str, str]:
    """Last part of each module name of this package -> the full name (nothing imported)."""
    return {info.name.rpartition(".")[2]: info.name
            for info in pkgutil.iter_modules(package.__path__, f"{package.__name__}.")}


def _discover() -> None:
    """Import every module of this package once and register the ``EXPERIMENT`` it defines."""
    global _DISCOVERED
    if _DISCOVERED:
        return
    for module_name in _package_modules().values():
        _register_module(module_name)
    _DISCOVERED = True


def experiments() -> dict[str, Experiment]:
    """Every registered experiment, by name (the package's are found on the first call)."""
    _discover()
    return dict(_REGISTERED)


def experiment(name: str) -> Experiment:
    """The entry called ``name``; ``ValueError`` naming the registered ones.

    A package experiment's module bears its name (a test checks it), so that module is
    looked in first: one job imports its own experiment only, not all of them."""
    if name not in _REGISTERED and name in _package_modules():
        _register_module(_package_modules()[name])
    entry = _REGISTERED.get(name) or experiments().get(name)
    if entry is None:
        raise ValueError(f"experiment.name must be one of {sorted(experiments())}, "
                         f"found {name!r}")
    return entry
