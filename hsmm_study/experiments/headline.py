"""The default job: the headline experiments on the configured (default: synthetic) data.

Runs each experiment of ``experiment.experiments`` with its default settings, the run's
``seed``, ``repeats``, ``n_jobs``, dataset and model, each into its own sub-folder of the
output dir (its figures and tables there), and returns their rows together with an
``experiment`` column.
"""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from hsmm_study.config import HeadlineConfig
from hsmm_study.experiments.registry import Experiment, experiment, experiments

logger = logging.getLogger(__name__)


def _runnable(entry: Experiment) -> bool:
    return entry.headline is not None and entry.group is None and entry.name != "headline"


def _part(name: str) -> Experiment:
    """The registered experiment ``name`` if the headline can run it (it has a ``headline``
    and its settings are its ``experiment`` node), else ``ValueError`` naming those that can."""
    try:
        entry = experiment(name)
    except ValueError:
        entry = None
    if entry is None or not _runnable(entry):
        known = sorted(n for n, e in experiments().items() if _runnable(e))
        raise ValueError(f"headline experiment {name!r} unknown; expected some of {known}")
    return entry


def sub_config(cfg: DictConfig, name: str) -> DictConfig:
    """``cfg`` with its ``experiment`` node replaced by ``name``'s default schema."""
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain["experiment"] = OmegaConf.to_container(OmegaConf.structured(_part(name).schema))
    return OmegaConf.create(plain)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the headline experiments; returns their tidy rows with an ``experiment`` column."""
    output_dir = Path(output_dir)
    tables = []
    for name in cfg.experiment.experiments:
        sub = sub_config(cfg, name)
        logger.info("headline: running %s", name)
        table = _part(name).run(sub, output_dir / name)
        table.insert(0, "experiment", name)
        tables.append(table)
    return pd.concat(tables, ignore_index=True, sort=False)


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """One line per experiment's headline number (``unit``: the dataset's)."""
    rows = []
    for name, block in results.groupby("experiment", sort=False):
        rows.extend(_part(name).headline(block, unit))
    return pd.DataFrame(rows)


EXPERIMENT = Experiment(name="headline", schema=HeadlineConfig, run=run, summary=summary,
                        repeated=True)
