"""The ``hsmm-study`` console script.

``hsmm-study [OVERRIDES]`` composes ``conf/config.yaml`` (found beside the package, so it
works from any folder) and runs the job in Hydra's output folder
(:func:`hsmm_study.experiments.jobs.run_job`: the experiment's ``run``, then
``results.csv`` and ``manifest.json``), then prints a summary. A job whose folder already
holds complete results for the same config and unchanged input files is skipped
(resume); changed input files run it again (the old manifest is removed first, so the
folder never vouches for stale results); a different config is refused (exit code 2), so
a folder never holds results labelled with another run's settings. ``hsmm-study collect
MULTIRUN_DIR`` merges a sweep's results;
``hsmm-study report [RESULTS_DIR]`` rebuilds ``reports/`` from collected runs and
``hsmm-study reproduce`` reruns every experiment that feeds the report (the plan in
``conf/reproduce/plan.yaml``, :mod:`hsmm_study.reproduction`), then rebuilds it;
``hsmm-study study RATINGS --out DIR`` is the short form of the user-study analysis.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from hsmm_study import reproduction
from hsmm_study.config import CONF_DIR, check_overrides
from hsmm_study.results import (
    MANIFEST_FILE,
    RESULTS_FILE,
    atomic_write_csv,
    collect,
)

logger = logging.getLogger(__name__)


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
    # lazily: the experiments load pandas and the models; ``hsmm-study --help`` starts fast
    import pandas as pd

    from hsmm_study.experiments.jobs import experiment, run_job, summary_table

    hydra_cfg = HydraConfig.get()
    output_dir = Path(hydra_cfg.runtime.output_dir)
    results = run_job(cfg, output_dir, overrides=list(hydra_cfg.overrides.task))
    if results is None:
        print(f"{cfg.experiment.name}: already complete in {output_dir} (skipped)")
        return
    with pd.option_context("display.width", 120, "display.max_rows", 60,
                           "display.float_format", "{:.4g}".format):
        print(summary_table(experiment(cfg.experiment.name), results).to_string(index=False))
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


def reproduce_main(argv: list[str]) -> int:
    """``hsmm-study reproduce``: run the report's plan (``conf/reproduce/plan.yaml``), then
    rebuild the report from its runs."""
    parser = argparse.ArgumentParser(
        prog="hsmm-study reproduce",
        description="Rerun every experiment that feeds the report (the steps of "
                    "conf/reproduce/plan.yaml), then rebuild the report.")
    parser.add_argument("--results", type=Path, default=None,
                        help="folder for the runs (relative to the working directory, like "
                             "--out; default outputs/reproduce in the repository)")
    parser.add_argument("--out", type=Path, default=Path("reports"),
                        help="report folder (relative to the working directory, unlike "
                             "--results; default %(default)s)")
    parser.add_argument("--profile", choices=reproduction.profiles(), default="full")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the steps' folders first (recompute everything)")
    parser.add_argument("--only", nargs="+", default=None, help="run only these steps")
    parser.add_argument("--repeats", type=int, default=None,
                        help="repeats of the repeated experiments (default: the plan's)")
    parser.add_argument("overrides", nargs="*", help="extra overrides for every step")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    # as given on the command line: relative to where the user is, not to the checkout
    results = (reproduction.DEFAULT_RESULTS_DIR if args.results is None
               else Path.cwd() / args.results)
    try:
        record = reproduction.run_plan(results, args.profile, extra=args.overrides,
                                       fresh=args.fresh, only=args.only, repeats=args.repeats)
    except ValueError as exc:  # a bad option or input: one line, as the other commands
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from hsmm_study.report.build import build_report  # lazily: matplotlib, pandas

    absolute = results if results.is_absolute() else reproduction.REPO_ROOT / results
    build_report(absolute, args.out)
    failed = [s["name"] for s in record["steps"] if s["status"] == "failed"]
    if failed:
        logging.getLogger(__name__).error(
            "steps failed: %s (the report says which results are missing)", failed)
        return 1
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
