"""Find the collected runs that feed the report.

A *run* is a folder holding a complete ``results.csv`` + ``manifest.json``
(``hsmm_study.results.is_complete``), its figures and extra tables. The results folder may
hold one folder per experiment, Hydra multirun folders (every complete job is a run), or a
``headline`` run, whose rows carry an ``experiment`` column and whose sub-folders hold each
experiment's figures: it is split into one run per experiment.
"""

from __future__ import annotations

import logging
import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hsmm_study.results import (
    MANIFEST_FILE,
    RESULTS_FILE,
    is_complete,
    job_overrides,
    read_manifest,
)

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Run:
    """One complete run: its experiment, folder, tidy results and manifest."""

    experiment: str
    folder: Path
    results: pd.DataFrame = field(repr=False)
    manifest: dict = field(repr=False)
    #: The command-line overrides the manifest recorded with the results (for older
    #: manifests Hydra's ``.hydra/overrides.yaml``); None when not run by Hydra.
    overrides: tuple[str, ...] | None = None
    #: The headline run this run was split from (None for a run of its own).
    parent: Path | None = None

    @property
    def config(self) -> dict:
        """The resolved config the run recorded."""
        return self.manifest.get("config", {}) or {}

    @property
    def dataset(self) -> str:
        """The dataset name the rows report (config's when the table is empty)."""
        names = self.results["dataset"].dropna().unique().tolist()
        if names:
            return ", ".join(str(n) for n in names)
        return str((self.config.get("dataset") or {}).get("name", "unknown"))

    def command(self, relative_to: Path | None = None) -> str | None:
        """The ``hsmm-study`` command that regenerates this run, or None without overrides;
        its folder as typed from ``relative_to`` (:func:`shown_path`) when given."""
        if self.overrides is None:
            return None
        folder = self.parent if self.parent is not None else self.folder
        shown = folder.as_posix() if relative_to is None else shown_path(folder, relative_to)
        parts = ["hsmm-study", *self.overrides, f"hydra.run.dir={shown}"]
        return " ".join(shlex.quote(p) for p in parts)


def shown_path(path: Path | str, base: Path | str) -> str:
    """``path`` as typed in a command run from ``base``: relative to it (``..`` steps when
    outside it) when the two share a folder below the file-system root, else absolute. A
    relative ``path`` is taken relative to the working directory."""
    path, base = Path(path).resolve(), Path(base).resolve()
    if os.path.commonpath([path, base]) == path.anchor:
        return path.as_posix()
    return Path(os.path.relpath(path, base)).as_posix()


def _experiment_name(manifest: dict, folder: Path) -> str:
    experiment = (manifest.get("config") or {}).get("experiment") or {}
    name = experiment.get("name") if isinstance(experiment, dict) else None
    if not name:
        raise ValueError(f"run {folder}: manifest config has no experiment.name; found "
                         f"config keys {sorted((manifest.get('config') or {}).keys())}")
    return str(name)


def _split_headline(run: Run) -> list[Run]:
    if "experiment" not in run.results.columns:
        raise ValueError(f"headline run {run.folder}: results.csv lacks the 'experiment' "
                         f"column; found {list(run.results.columns)}")
    parts = []
    for name, rows in run.results.groupby("experiment", sort=False):
        sub_config = dict(run.config)
        sub_config["experiment"] = {"name": str(name)}
        manifest = {**run.manifest, "config": sub_config}
        parts.append(Run(str(name), run.folder / str(name),
                         rows.drop(columns="experiment").reset_index(drop=True), manifest,
                         run.overrides, parent=run.folder))
    return parts


def load_run(folder: Path) -> list[Run]:
    """The run(s) of one complete folder (a headline run gives one run per experiment)."""
    folder = Path(folder)
    if not is_complete(folder):
        raise ValueError(f"{folder} is not a complete run: expected {RESULTS_FILE} and a "
                         f"{MANIFEST_FILE} vouching for it")
    manifest = read_manifest(folder) or {}
    results = pd.read_csv(folder / RESULTS_FILE)
    overrides = job_overrides(folder, manifest)
    run = Run(_experiment_name(manifest, folder), folder, results, manifest,
              None if overrides is None else tuple(overrides))
    return _split_headline(run) if run.experiment == "headline" else [run]


def find_runs(results_dir: Path) -> dict[str, list[Run]]:
    """Every complete run under ``results_dir``, grouped by experiment name (sorted paths).

    Incomplete folders (a ``results.csv`` without a manifest vouching for it) are skipped
    with a warning.
    """
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise ValueError(f"results_dir must be a folder of collected runs; {results_dir} is "
                         "not a folder (run the experiments first: `hsmm-study reproduce "
                         "--results FOLDER`, or pass the folder your runs are in)")
    candidates = sorted({p.parent for p in results_dir.rglob(RESULTS_FILE)}
                        | {p.parent for p in results_dir.rglob(MANIFEST_FILE)})
    runs: dict[str, list[Run]] = {}
    headline_dirs: list[Path] = []
    for folder in candidates:
        if any(folder.is_relative_to(h) and folder != h for h in headline_dirs):
            continue  # an experiment sub-folder of a headline run (holds no results)
        if not is_complete(folder):
            logger.warning("skipping %s: results without a manifest vouching for them", folder)
            continue
        for run in load_run(folder):
            if run.parent is not None:
                headline_dirs.append(run.parent)
            runs.setdefault(run.experiment, []).append(run)
    logger.info("found %d run(s) under %s: %s", sum(map(len, runs.values())), results_dir,
                {k: len(v) for k, v in runs.items()})
    return runs
