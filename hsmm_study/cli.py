"""The ``hsmm-study`` console script.

``hsmm-study [OVERRIDES]`` composes ``conf/config.yaml`` (found beside the package, so it
works from any folder), runs ``hsmm_study.experiments.<experiment.name>.run(cfg,
output_dir)`` in Hydra's output folder, writes ``results.csv`` then ``manifest.json`` and
prints a summary. A job whose folder already holds complete results for the same config and
unchanged input files is skipped (resume); changed input files run it again (the old
manifest is removed first, so the folder never vouches for stale results); a different
config is refused (exit code 2), so a folder never holds results labelled with another
run's settings. ``hsmm-study collect MULTIRUN_DIR`` merges a sweep's results;
``hsmm-study report [RESULTS_DIR]`` rebuilds ``reports/`` from collected runs and
``hsmm-study reproduce`` reruns every experiment that feeds the report, then rebuilds it;
``hsmm-study study RATINGS --out DIR`` is the short form of the user-study analysis.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

if TYPE_CHECKING:  # pandas loads when a job runs: ``hsmm-study --help`` starts faster
    import pandas as pd

from hsmm_study import config as config_module
from hsmm_study.config import CONF_DIR, check_overrides, validate_config
from hsmm_study.results import (
    MANIFEST_FILE,
    RESULTS_FILE,
    atomic_write_csv,
    changed_inputs,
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


def input_files(cfg: DictConfig, module) -> list[Path]:
    """The data files a job reads: its dataset's and those the experiment names itself."""
    # the data layer is imported when a job runs, not when the console script starts
    from hsmm_study.data.loading import dataset_files

    files = dataset_files(cfg.dataset) if cfg.get("dataset") is not None else []
    if hasattr(module, "input_files"):
        files += list(module.input_files(cfg))
    return files


def run_job(cfg: DictConfig, output_dir: Path,
            overrides: list[str] | None = None) -> pd.DataFrame | None:
    """Run one configured job into ``output_dir``; None when it was already complete.

    ``ValueError`` when ``output_dir`` holds a complete run of another config (its results
    are kept; choose another folder). ``overrides`` (the command line) go into the manifest.
    """
    output_dir = Path(output_dir)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    validate_config(cfg)
    module = experiment_module(cfg.experiment.name)
    inputs = input_files(cfg, module)
    if is_complete(output_dir):
        manifest = read_manifest(output_dir) or {}
        differences = config_differences(manifest.get("config", {}), resolved)
        if differences:
            raise ValueError(
                f"{output_dir} holds a complete run of another configuration "
                f"({'; '.join(differences)}); its results are kept: run into another folder "
                "(hydra.run.dir=... or hydra.sweep.dir=...) or delete that one first"
            )
        changes = changed_inputs(manifest, inputs)
        if not changes:
            logger.info("skipping %s: complete results for this config exist", output_dir)
            return None
        logger.warning("re-running %s: its input data changed since the complete run: %s",
                       output_dir, "; ".join(changes))
        (output_dir / MANIFEST_FILE).unlink()  # the old results no longer count as complete
    start = time.perf_counter()
    results = module.run(cfg, output_dir)
    wall_time = time.perf_counter() - start
    write_results(results, output_dir)
    write_manifest(output_dir, cfg, seed=cfg.seed, wall_time=wall_time, inputs=inputs,
                   overrides=overrides)
    logger.info("%s finished in %.1f s: %d result rows", cfg.experiment.name, wall_time,
                len(results))
    return results


class SweepProgress(Callback):
    """Hydra callback: a progress bar over a multirun's jobs on stderr (off when stderr is
    not a terminal). Only with the basic launcher, whose jobs run in this process (other
    launchers run the job callbacks in their workers)."""

    def __init__(self) -> None:
        self._bar = None

    @staticmethod
    def _n_jobs(config) -> int | None:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        items = list(config.hydra.overrides.task)
        params = config.hydra.sweeper.get("params") or {}
        items += [f"{key}={value}" for key, value in params.items()]
        try:
            parsed = OverridesParser.create().parse_overrides(items)
        except Exception:  # noqa: BLE001 - a count is a nicety; the sweeper reports errors
            return None
        total = 1
        for item in parsed:
            if item.is_sweep_override():
                total *= len(list(item.sweep_string_iterator()))
        return total

    def on_multirun_start(self, config, **kwargs) -> None:
        if not str(config.hydra.launcher.get("_target_", "")).endswith("BasicLauncher"):
            return
        from tqdm import tqdm

        self._bar = tqdm(total=self._n_jobs(config), desc="sweep", unit="job", file=sys.stderr,
                         disable=not sys.stderr.isatty())

    def on_job_end(self, config, job_return, **kwargs) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def on_multirun_end(self, config, **kwargs) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


#: Set by ``--debug``: bad-input errors raise with their traceback instead of one line.
_DEBUG = False


def full_errors() -> bool:
    """True when errors should keep their traceback (``--debug`` or HYDRA_FULL_ERROR=1)."""
    return _DEBUG or os.environ.get("HYDRA_FULL_ERROR") == "1"


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_entry(cfg: DictConfig) -> None:
    try:
        _run_configured(cfg)
    except (ValueError, TypeError) as exc:  # bad input: one line, exit code 2
        if full_errors():
            raise
        print(f"error: {exc}\n(the full traceback: hsmm-study --debug ... or "
              "HYDRA_FULL_ERROR=1)", file=sys.stderr)
        sys.exit(2)


def _run_configured(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    output_dir = Path(hydra_cfg.runtime.output_dir)
    results = run_job(cfg, output_dir, overrides=list(hydra_cfg.overrides.task))
    if results is None:
        print(f"{cfg.experiment.name}: already complete in {output_dir} (skipped)")
        return
    import pandas as pd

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
    global _DEBUG
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--debug" in argv:
        _DEBUG = True
        argv = [a for a in argv if a != "--debug"]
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
