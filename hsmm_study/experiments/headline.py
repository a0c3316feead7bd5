"""The default job: the headline experiments on the configured (default: synthetic) data.

Runs each experiment of ``experiment.experiments`` with its default settings, the run's
``seed``, ``repeats``, ``n_jobs``, dataset and model, each into its own sub-folder of the
output dir (its figures and tables there), and returns their rows together with an
``experiment`` column.
"""

from __future__ import annotations

import importlib
import logging
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from hsmm_study.config import EXPERIMENT_SCHEMAS

logger = logging.getLogger(__name__)


def sub_config(cfg: DictConfig, name: str) -> DictConfig:
    """``cfg`` with its ``experiment`` node replaced by ``name``'s default schema."""
    if name not in EXPERIMENT_SCHEMAS or name == "headline":
        known = sorted(set(EXPERIMENT_SCHEMAS) - {"headline"})
        raise ValueError(f"headline experiment {name!r} unknown; expected some of {known}")
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain["experiment"] = OmegaConf.to_container(OmegaConf.structured(EXPERIMENT_SCHEMAS[name]))
    return OmegaConf.create(plain)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the headline experiments; returns their tidy rows with an ``experiment`` column."""
    output_dir = Path(output_dir)
    tables = []
    for name in cfg.experiment.experiments:
        sub = sub_config(cfg, name)
        logger.info("headline: running %s", name)
        module = importlib.import_module(f"hsmm_study.experiments.{name}")
        table = module.run(sub, output_dir / name)
        table.insert(0, "experiment", name)
        tables.append(table)
    return pd.concat(tables, ignore_index=True, sort=False)


def summary(results: pd.DataFrame) -> pd.DataFrame:
    """One line per experiment's headline number."""
    rows = []
    for name, block in results.groupby("experiment", sort=False):
        module = importlib.import_module(f"hsmm_study.experiments.{name}")
        rows.extend(module.headline(block))
    return pd.DataFrame(rows)
