"""The ``hsmm-study`` console script.

``hsmm-study [OVERRIDES]`` composes ``conf/config.yaml`` (found beside the package, so it
works from any folder), runs ``hsmm_study.experiments.<experiment.name>.run(cfg,
output_dir)`` in Hydra's output folder, writes ``results.csv`` then ``manifest.json`` and
prints a summary. A job whose folder already holds complete results for the same config is
skipped (resume). ``hsmm-study collect MULTIRUN_DIR`` merges a sweep's results;
``hsmm-study report [RESULTS_DIR]`` rebuilds ``reports/`` from collected runs and
``hsmm-study reproduce`` reruns every experiment that feeds the report, then rebuilds it;
``hsmm-study study RATINGS --out DIR`` is the short form of the user-study analysis.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import time
from pathlib import Path

import hydra
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from hsmm_study import config as config_module
from hsmm_study.config import CONF_DIR, check_overrides
from hsmm_study.results import (
    MANIFEST_FILE,
    RESULTS_FILE,
    atomic_write_csv,
    collect,
    is_complete,
    read_manifest,
    write_manifest,
    write_results,
)

logger = logging.getLogger(__name__)
#: Keys that change speed, not results: ignored when deciding whether a job can be resumed.
SPEED_ONLY_KEYS = ("n_jobs",)


def _comparable(config: dict) -> dict:
    return {k: v for k, v in config.items() if k not in SPEED_ONLY_KEYS}


def experiment_module(name: str):
    """The module ``hsmm_study.experiments.<name>``; ``ValueError`` naming the known ones."""
    known = sorted({*config_module.EXPERIMENT_SCHEMAS, *config_module.EXTERNAL_EXPERIMENTS})
    if name not in known:
        raise ValueError(f"experiment.name must be one of {known}, found {name!r}")
    return importlib.import_module(f"hsmm_study.experiments.{name}")


def summary_table(module, results: pd.DataFrame) -> pd.DataFrame:
    """The experiment's own ``summary(results)`` or the mean/SD/count per model and metric."""
    if hasattr(module, "summary"):
        return module.summary(results)
    return (
        results.groupby(["model", "metric"], sort=False)["value"]
        .agg(["mean", "std", "count"])
        .reset_index()
    )


def run_job(cfg: DictConfig, output_dir: Path) -> pd.DataFrame | None:
    """Run one configured job into ``output_dir``; None when it was already complete."""
    output_dir = Path(output_dir)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    if is_complete(output_dir):
        previous = (read_manifest(output_dir) or {}).get("config", {})
        if _comparable(previous) == _comparable(resolved):
            logger.info("skipping %s: complete results for this config exist", output_dir)
            return None
        logger.warning("re-running %s: its complete results came from another config",
                       output_dir)
    module = experiment_module(cfg.experiment.name)
    start = time.perf_counter()
    results = module.run(cfg, output_dir)
    wall_time = time.perf_counter() - start
    write_results(results, output_dir)
    write_manifest(output_dir, cfg, seed=cfg.seed, wall_time=wall_time)
    logger.info("%s finished in %.1f s: %d result rows", cfg.experiment.name, wall_time,
                len(results))
    return results


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_entry(cfg: DictConfig) -> None:
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    results = run_job(cfg, output_dir)
    if results is None:
        print(f"{cfg.experiment.name}: already complete in {output_dir} (skipped)")
        return
    module = experiment_module(cfg.experiment.name)
    with pd.option_context("display.width", 120, "display.max_rows", 60,
                           "display.float_format", "{:.4g}".format):
        print(summary_table(module, results).to_string(index=False))
    print(f"\n{cfg.experiment.name}: results in {output_dir / RESULTS_FILE}, "
          f"manifest in {output_dir / MANIFEST_FILE}")


def collect_main(argv: list[str]) -> int:
    """``hsmm-study collect MULTIRUN_DIR [--output FILE]``."""
    parser = argparse.ArgumentParser(
        prog="hsmm-study collect",
        description="Merge the results of every complete job of a multirun folder.",
    )
    parser.add_argument("multirun_dir", type=Path)
    parser.add_argument("--output", type=Path, default=None,
                        help="where to write the merged CSV (default MULTIRUN_DIR/collected.csv)")
    args = parser.parse_args(argv)
    try:
        table = collect(args.multirun_dir)
    except ValueError as exc:  # a wrong or empty folder: a message, not a traceback
        print(f"error: {exc}", file=sys.stderr)
        return 2
    output = args.output or args.multirun_dir / "collected.csv"
    atomic_write_csv(table, output)
    print(f"collected {len(table)} rows from {table['job'].nunique()} jobs into {output}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "collect":
        return collect_main(argv[1:])
    if argv and argv[0] == "report":
        from hsmm_study.report.build import main as report_main

        return report_main(argv[1:])
    if argv and argv[0] == "study":
        from hsmm_study.study.analysis import main as study_main

        return study_main(argv[1:])
    if argv and argv[0] == "reproduce":
        from hsmm_study.report.reproduce import main as reproduce_main

        return reproduce_main(argv[1:])
    if not (CONF_DIR / "config.yaml").is_file():
        print(f"error: the config folder {CONF_DIR} is missing; hsmm-study runs from a "
              "checkout installed with `pip install -e .`", file=sys.stderr)
        return 2
    from hydra._internal.utils import get_args_parser

    known, _ = get_args_parser().parse_known_args(argv)
    if not (known.help or known.hydra_help or known.info or known.shell_completion):
        try:
            check_overrides(known.overrides)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    saved = sys.argv
    sys.argv = [saved[0] if saved else "hsmm-study", *argv]
    try:
        _hydra_entry()
    finally:
        sys.argv = saved
    return 0


if __name__ == "__main__":
    sys.exit(main())
