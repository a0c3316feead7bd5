"""One configured job: run an experiment into a folder, with its results and manifest.

:func:`run_job` is what ``hsmm-study`` runs per Hydra job and the reproduction's steps run
through the console script: it validates the config, refuses a folder that holds a
complete run of another config, skips one that holds this config's complete results
(resume; changed input files run it again), runs the registered experiment's ``run``
(:func:`hsmm_study.experiments.registry.experiment`) and writes ``results.csv`` then
``manifest.json`` (:mod:`hsmm_study.results`). The whole job holds the folder's lock
(:func:`hsmm_study.results.run_lock`); the experiment writes into a staging folder whose
files move into place only when the run succeeded and its inputs did not change while it
read them (fingerprints taken before and compared after).
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from hsmm_study.config_rules import validate_config
from hsmm_study.data.loading import dataset_files
from hsmm_study.experiments.registry import Experiment, experiment
from hsmm_study.results import (
    MANIFEST_FILE,
    ProblemList,
    changed_inputs,
    check_inputs_unchanged,
    fingerprint,
    is_complete,
    publish_run,
    read_manifest,
    run_lock,
    staging_folder,
    write_results,
)

logger = logging.getLogger(__name__)
#: Keys that change speed, not results: ignored when deciding whether a job can be resumed.
SPEED_ONLY_KEYS = ("n_jobs",)


def _comparable(config: dict) -> dict:
    return {k: v for k, v in config.items() if k not in SPEED_ONLY_KEYS}


def summary_table(entry: Experiment, results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """The experiment's own ``summary(results, unit)`` (``unit``: the dataset's, for its
    labels) or the mean/SD/count per metric."""
    if entry.summary is not None:
        return entry.summary(results, unit)
    return (
        results.groupby("metric", sort=False)["value"]
        .agg(["mean", "std", "count"])
        .reset_index()
    )


def _flatten(config, prefix: str = "") -> dict:
    if not isinstance(config, dict):
        return {prefix: config}
    flat = {}
    for key, value in config.items():
        flat.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return flat


def config_differences(previous: dict, current: dict, limit: int = 5) -> list[str]:
    """``key: old -> new`` for the (first ``limit``) keys where two resolved configs differ."""
    old, new = _flatten(_comparable(previous)), _flatten(_comparable(current))
    absent = "<absent>"
    keys = sorted(k for k in old.keys() | new.keys() if old.get(k, absent) != new.get(k, absent))
    shown = [f"{k}: {old.get(k, absent)!r} -> {new.get(k, absent)!r}" for k in keys[:limit]]
    return shown + ([f"... and {len(keys) - limit} more"] if len(keys) > limit else [])


def input_files(cfg: DictConfig, entry: Experiment) -> list[Path]:
    """The data files a job reads: its dataset's and those the experiment names itself."""
    files = dataset_files(cfg.dataset) if cfg.get("dataset") is not None else []
    if entry.input_files is not None:
        files += list(entry.input_files(cfg))
    return files


def run_job(cfg: DictConfig, output_dir: Path,
            overrides: list[str] | None = None) -> pd.DataFrame | None:
    """Run one configured job into ``output_dir``; None when it was already complete.

    ``ValueError`` when ``output_dir`` holds a complete run of another config (its results
    are kept; choose another folder), when another run holds its lock
    (:class:`hsmm_study.results.RunFolderLocked`) or when an input changed during the run
    (:class:`hsmm_study.results.InputChangedError`). ``overrides`` (the command line) go
    into the manifest. A :class:`hsmm_study.results.ProblemList` leaves its full list in
    ``output_dir``.
    """
    output_dir = Path(output_dir)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    validate_config(cfg)
    entry = experiment(cfg.experiment.name)
    inputs = input_files(cfg, entry)
    with run_lock(output_dir):
        if is_complete(output_dir):
            manifest = read_manifest(output_dir) or {}
            differences = config_differences(manifest.get("config", {}), resolved)
            if differences:
                raise ValueError(
                    f"{output_dir} holds a complete run of another configuration "
                    f"({'; '.join(differences)}); its results are kept: run into another "
                    "folder (hydra.run.dir=... or hydra.sweep.dir=...) or delete that one first"
                )
            changes = changed_inputs(manifest, inputs)
            if not changes:
                logger.info("skipping %s: complete results for this config exist", output_dir)
                return None
            logger.warning("re-running %s: its input data changed since the complete run: %s",
                           output_dir, "; ".join(changes))
            (output_dir / MANIFEST_FILE).unlink()  # the old results no longer count
        before = [fingerprint(p) for p in inputs]
        staging = staging_folder(output_dir)
        try:
            start = time.perf_counter()
            results = entry.run(cfg, staging)
            wall_time = time.perf_counter() - start
            write_results(results, staging)
            check_inputs_unchanged(before)
            publish_run(staging, output_dir, cfg, seed=cfg.seed, wall_time=wall_time,
                        inputs=before, overrides=overrides)
        except ProblemList as problems:
            try:
                problems.write(output_dir)
            except OSError as error:  # the problems matter more than their file
                logger.warning("the list of problems could not be written: %s", error)
            raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    logger.info("%s finished in %.1f s: %d result rows", cfg.experiment.name, wall_time,
                len(results))
    return results
