"""The experiment registry: one :class:`Experiment` entry per experiment.

Each experiment module of this package ends with ``EXPERIMENT = Experiment(...)``: its
schema, its callables and the names of the files it writes (module constants that the
report imports). :func:`experiments` finds every module of ``hsmm_study.experiments`` that
defines one (no list to edit; :mod:`hsmm_study.registry`); plugins and tests add theirs with
:func:`register_experiment`.
This module is light: it imports no experiment until one is asked for (:func:`experiment`
imports only the module of that name, :func:`experiments` all of them).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hsmm_study.config import store_experiment_schema
from hsmm_study.registry import Registry, check_named_entry


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One experiment: what runs it and what it writes.

    ``schema`` is the dataclass of its ``experiment`` node or, when ``group`` is set, of the
    config group ``group`` that holds its settings (its ``experiment`` node then holds only
    the name). ``run(cfg, output_dir) -> DataFrame`` writes its tables and figures into
    ``output_dir`` and returns the tidy results; ``summary(results, unit) -> DataFrame`` is
    what the CLI prints (default: mean/SD/count per model and metric); ``headline(results,
    unit) -> list[dict]`` its rows in the headline job (``unit``: the dataset's,
    :func:`~hsmm_study.data.loading.dataset_units`, for labels); ``input_files(cfg) ->
    list[Path]`` the files it reads besides the dataset's (fingerprinted in the manifest).
    ``tables``/``figures``: the file names it writes into its folder (a figure also as PDF;
    ``{...}`` in a name stands for a part it fills in, e.g. ``placement_{metric}.png``);
    ``repeated``: its ``repeats`` draw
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
        check_named_entry("experiment", self.name, self.schema, {
            what: (getattr(self, what), what == "run")
            for what in ("run", "summary", "headline", "input_files")})
        for what in ("tables", "figures"):
            files = getattr(self, what)
            if not (isinstance(files, tuple) and all(isinstance(f, str) for f in files)):
                raise TypeError(f"experiment {self.name!r}: {what} must be a tuple of file "
                                f"names, found {files!r}")


def _store_schema(entry: Experiment, registered: dict) -> None:
    store_experiment_schema(entry.name, entry.schema, entry.group)


#: The package's experiments: every module of ``hsmm_study.experiments`` that assigns
#: ``EXPERIMENT``; a module bears its experiment's name (a test checks it).
EXPERIMENT_REGISTRY = Registry("experiment", Experiment, "hsmm_study.experiments",
                               "EXPERIMENT", on_register=_store_schema)


def register_experiment(entry: Experiment) -> Experiment:
    """Add ``entry`` to the registry and its schemas to Hydra's ConfigStore; returns it.

    Registering the same entry again is a no-op; another entry of a registered name is a
    ``ValueError``."""
    return EXPERIMENT_REGISTRY.register(entry)


def unregister_experiment(name: str) -> None:
    """Remove experiment ``name`` from the registry (e.g. a test's); its stored schema stays,
    unused. ``ValueError`` when no experiment of that name is registered."""
    EXPERIMENT_REGISTRY.unregister(name)


def experiments() -> dict[str, Experiment]:
    """Every registered experiment, by name (the package's are found on the first call)."""
    return EXPERIMENT_REGISTRY.all()


def experiment(name: str) -> Experiment:
    """The entry called ``name``; ``ValueError`` naming the registered ones. One job imports
    its own experiment's module only, not all of them."""
    return EXPERIMENT_REGISTRY.get(name)
