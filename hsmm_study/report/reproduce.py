"""Rerun every experiment that feeds the report, then rebuild the report.

``python -m hsmm_study.report.reproduce [--results DIR] [--profile full|quick] [--fresh]``
runs the steps of :func:`plan` one after the other, each as ``hsmm-study OVERRIDES
hydra.run.dir=DIR/STEP`` in its own process (its progress goes to the terminal), writes
``DIR/reproduce.json`` (every step's command, status and wall time), then calls
:func:`hsmm_study.report.build.build_report`. A step whose folder already holds complete
results for the same config is skipped by the CLI (resume); ``--fresh`` deletes the steps'
folders first so everything is recomputed.

Profiles: ``full`` is the reported reproduction (the real NuiSI data from
``../shared/data`` for the model experiments and the Pepper trials, 100 repeats as in the
reference, the simulated example study); ``quick`` runs every step on the built-in
synthetic data with 3 repeats, to check the pipeline in a few minutes.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import os
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from hsmm_study.config import CONF_DIR
from hsmm_study.results import atomic_write_text

logger = logging.getLogger(__name__)

#: The repository root: the CLI runs there, so relative data paths resolve.
REPO_ROOT = CONF_DIR.parent
DEFAULT_RESULTS_DIR = Path("outputs") / "reproduce"
PLAN_FILE = "reproduce.json"
PROFILES = ("full", "quick")
#: Repeats of the repeated experiments in the full profile (the reference used 100).
FULL_REPEATS = 100
QUICK_REPEATS = 3
#: Training demonstrations per repeat. NuiSI has 7-9 training demos per interaction (the
#: synthetic default 19); a batch of the reference's 15 (drawn from its 24-56 training
#: recordings per interaction) would take all of NuiSI's in every repeat, making the repeats
#: identical.
BATCH_SIZE = 6
#: The classifier experiment resamples every demonstration to this many steps, as the
#: reference did.
CLASSIFIER_STEPS = 250
#: The regularisation ablation of the model comparison and the classifier: the package's
#: default (reg relative to each dimension's variance) beside absolute reg, and beside the
#: reference implementation's protocol (absolute reg at k-bins, reg**2 per M-step).
REG_ABLATION = {
    "absolute_reg": ("model.reg_scale=absolute",),
    "reference_reg": ("model.reg_scale=absolute", "model.reg_schedule=init_then_squared"),
}


@dataclass(frozen=True)
class Step:
    """One run of the reproduction: its folder name under the results dir and overrides."""

    name: str
    experiment: str
    overrides: tuple[str, ...]

    def command(self, results_dir: Path) -> str:
        """The shell command of this step, run from the repository root (a folder inside the
        repository is shown relative to it, so no machine's path is recorded)."""
        folder = Path(results_dir) / self.name
        if folder.is_absolute():
            try:
                folder = folder.resolve().relative_to(REPO_ROOT.resolve())
            except ValueError:
                pass
        parts = ["hsmm-study", *self.overrides, f"hydra.run.dir={folder.as_posix()}"]
        return " ".join(shlex.quote(p) for p in parts)


def plan(profile: str = "full", extra: Sequence[str] = (), repeats: int | None = None
         ) -> list[Step]:
    """The reproduction steps of ``profile``; ``extra`` overrides go to every step and
    ``repeats`` (None: the profile's) to every repeated experiment.

    ``full``: NuiSI (``dataset=nuisi``) for every model experiment and the Pepper trials,
    ``repeats=100`` and ``n_jobs=2`` where repeats apply, the simulated example study.
    ``quick``: the synthetic default data and ``repeats=3``. Both draw training batches of
    :data:`BATCH_SIZE` demonstrations.
    """
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, found {profile!r}")
    full = profile == "full"
    data = ("dataset=nuisi",) if full else ()
    batch = (f"experiment.batch_size={BATCH_SIZE}",)
    if repeats is None:
        repeats = FULL_REPEATS if full else QUICK_REPEATS
    repeated = (f"repeats={int(repeats)}",
                "n_jobs=2" if full else "n_jobs=1")
    extra = tuple(extra)
    steps = [
        Step("hyperparameters", "hyperparameters",
             ("experiment=hyperparameters", *data)),
        Step("model_comparison", "model_comparison",
             ("experiment=model_comparison", *data, *batch, *repeated)),
        *(Step(f"model_comparison_{name}", "model_comparison",
               ("experiment=model_comparison", *data, *batch, *repeated,
                "experiment.approaches=[reference]", *reg))
          for name, reg in REG_ABLATION.items()),
        Step("classifier_accuracy", "classifier_accuracy",
             ("experiment=classifier_accuracy", *data, *batch, *repeated,
              f"features.n_steps={CLASSIFIER_STEPS}")),
        *(Step(f"classifier_accuracy_{name}", "classifier_accuracy",
               ("experiment=classifier_accuracy", *data, *batch, *repeated,
                f"features.n_steps={CLASSIFIER_STEPS}", *reg))
          for name, reg in REG_ABLATION.items()),
        Step("noise_test", "noise_test", ("experiment=noise_test", *data, *batch, *repeated)),
        *(Step(f"noise_test_{name}", "noise_test",
               ("experiment=noise_test", *data, *batch, *repeated, *reg))
          for name, reg in REG_ABLATION.items()),
        Step("regularisation", "regularisation",
             ("experiment=regularisation", *data, *batch, *repeated)),
        Step("model_inspection_handshake", "model_inspection",
             ("experiment=model_inspection", *data, "experiment.interaction=handshake")),
        Step("model_inspection_rocket_fist_bump", "model_inspection",
             ("experiment=model_inspection", *data, "experiment.interaction=rocket_fist_bump")),
        Step("pepper_trials", "pepper_trials", ("experiment=pepper_trials", *data)),
        Step("study_analysis", "study_analysis", ("experiment=study_analysis",)),
    ]
    return [Step(s.name, s.experiment, s.overrides + extra) for s in steps]


def commands_for(experiment: str, results_dir: Path, profile: str = "full") -> list[str]:
    """The commands of the steps of ``profile`` that produce ``experiment``'s runs."""
    return [s.command(results_dir) for s in plan(profile) if s.experiment == experiment]


def available(experiment: str) -> bool:
    """Whether ``hsmm_study.experiments.<experiment>`` is installed."""
    return importlib.util.find_spec(f"hsmm_study.experiments.{experiment}") is not None


def run_step_subprocess(step: Step, folder: Path) -> int:
    """Run ``step`` with the console script in a child process; returns its exit code."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    args = [sys.executable, "-m", "hsmm_study.cli", *step.overrides,
            f"hydra.run.dir={folder.as_posix()}"]
    return subprocess.run(args, cwd=REPO_ROOT, env=env, check=False).returncode


def run_step_inprocess(step: Step, folder: Path) -> int:
    """Run ``step`` in this process: the config composed as the CLI does, then
    ``hsmm_study.cli.run_job`` (results, manifest, figures); for tests and notebooks."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from hsmm_study.cli import run_job
    from hsmm_study.config import check_overrides, register_configs

    check_overrides(list(step.overrides))
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name="config", overrides=list(step.overrides))
    finally:
        GlobalHydra.instance().clear()
    cwd = Path.cwd()
    os.chdir(REPO_ROOT)
    try:
        run_job(cfg, folder.resolve())
    finally:
        os.chdir(cwd)
    return 0


def reproduce(results_dir: Path = DEFAULT_RESULTS_DIR, profile: str = "full", *,
              extra: Sequence[str] = (), fresh: bool = False, out_dir: Path | None = None,
              runner: Callable[[Step, Path], int] = run_step_subprocess,
              only: Sequence[str] | None = None, repeats: int | None = None) -> dict:
    """Run the steps of ``plan(profile, extra)`` into ``results_dir``, then build the report
    into ``out_dir`` (None: do not build). Returns the record written to ``reproduce.json``.

    Steps whose experiment module is not installed are recorded as ``unavailable``; a step
    that fails is recorded as ``failed`` and the others still run. ``only`` restricts the
    run to the named steps.
    """
    results_dir = Path(results_dir)
    absolute = results_dir if results_dir.is_absolute() else REPO_ROOT / results_dir
    steps = plan(profile, extra, repeats)
    if only is not None:
        unknown = sorted(set(only) - {s.name for s in steps})
        if unknown:
            raise ValueError(f"unknown steps {unknown}; expected some of "
                             f"{[s.name for s in steps]}")
        steps = [s for s in steps if s.name in set(only)]
    absolute.mkdir(parents=True, exist_ok=True)
    record = {"profile": profile, "extra_overrides": list(extra), "repeats": repeats,
              "steps": []}
    start_all = time.perf_counter()
    for index, step in enumerate(steps, start=1):
        folder = absolute / step.name
        entry = {"name": step.name, "experiment": step.experiment,
                 "folder": step.name, "command": step.command(results_dir)}
        if not available(step.experiment):
            logger.warning("[%d/%d] %s: hsmm_study.experiments.%s is not installed; skipped",
                           index, len(steps), step.name, step.experiment)
            record["steps"].append({**entry, "status": "unavailable", "wall_time_s": 0.0})
            continue
        if fresh and folder.exists():
            logger.info("[%d/%d] %s: --fresh, removing %s", index, len(steps), step.name,
                        folder)
            shutil.rmtree(folder)
        logger.info("[%d/%d] %s: %s", index, len(steps), step.name, entry["command"])
        start = time.perf_counter()
        try:
            code = runner(step, folder)
        except Exception as exc:  # a failing step must not stop the others
            logger.error("%s failed: %s: %s", step.name, type(exc).__name__, exc)
            code = 1
        seconds = time.perf_counter() - start
        status = "ok" if code == 0 else "failed"
        logger.info("[%d/%d] %s: %s in %.1f s (%.1f s elapsed)", index, len(steps), step.name,
                    status, seconds, time.perf_counter() - start_all)
        record["steps"].append({**entry, "status": status, "wall_time_s": round(seconds, 2)})
    previous = absolute / PLAN_FILE
    if only is not None and previous.is_file():
        ran = {s["name"] for s in record["steps"]}
        kept = [s for s in json.loads(previous.read_text(encoding="utf-8")).get("steps", [])
                if s["name"] not in ran]
        record["steps"] = kept + record["steps"]
    atomic_write_text(previous, json.dumps(record, indent=2) + "\n")
    if out_dir is not None:
        from hsmm_study.report.build import build_report

        build_report(absolute, out_dir)
    return record


def main(argv: Sequence[str] | None = None) -> int:
    """``hsmm-study reproduce``: rerun the report's experiments, then rebuild the report."""
    parser = argparse.ArgumentParser(
        prog="hsmm-study reproduce",
        description="Rerun every experiment that feeds the report, then rebuild the report.")
    parser.add_argument("--results", type=Path, default=None,
                        help="folder for the runs (relative to the working directory, like "
                             "--out; default outputs/reproduce in the repository)")
    parser.add_argument("--out", type=Path, default=Path("reports"),
                        help="report folder (relative to the working directory, unlike "
                             "--results; default %(default)s)")
    parser.add_argument("--profile", choices=PROFILES, default="full")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the steps' folders first (recompute everything)")
    parser.add_argument("--only", nargs="+", default=None, help="run only these steps")
    parser.add_argument("--repeats", type=int, default=None,
                        help="repeats of the repeated experiments (default: the profile's)")
    parser.add_argument("overrides", nargs="*", help="extra overrides for every step")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    # as given on the command line: relative to where the user is, not to the checkout
    results = DEFAULT_RESULTS_DIR if args.results is None else Path.cwd() / args.results
    try:
        record = reproduce(results, args.profile, extra=args.overrides, fresh=args.fresh,
                           out_dir=args.out, only=args.only, repeats=args.repeats)
    except ValueError as exc:  # a bad option or input: one line, as the other commands
        print(f"error: {exc}", file=sys.stderr)
        return 2
    failed = [s["name"] for s in record["steps"] if s["status"] == "failed"]
    if failed:
        logger.error("steps failed: %s (the report says which results are missing)", failed)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
