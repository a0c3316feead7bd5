"""The report's runs: the plan in ``conf/reproduce/plan.yaml`` and running it.

:func:`plan` reads the steps (each an experiment config of ``conf/experiment/report/`` plus
a few overrides) and a profile's extra overrides; :func:`run_plan` runs every step as
``hsmm-study OVERRIDES hydra.run.dir=DIR/STEP`` in its own process and writes
``DIR/reproduce.json`` (every step's command, status and wall time). ``hsmm-study
reproduce`` (the CLI) runs the plan, then builds the report. A step whose folder already
holds complete results for the same config is skipped by the CLI (resume); ``fresh``
deletes the steps' folders first so everything is recomputed. A step's experiment is the
last part of its config's name, looked up in :mod:`hsmm_study.experiments.registry` (which
also says whether it is ``repeated``, so ``repeats`` applies).
"""

from __future__ import annotations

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

import yaml

from hsmm_study.config import CONF_DIR
from hsmm_study.experiments.registry import experiments
from hsmm_study.results import atomic_write_text

logger = logging.getLogger(__name__)

#: The repository root: the CLI runs there, so relative data paths resolve.
REPO_ROOT = CONF_DIR.parent
PLAN_YAML = CONF_DIR / "reproduce" / "plan.yaml"
DEFAULT_RESULTS_DIR = Path("outputs") / "reproduce"
#: The record of a reproduction, in its results folder.
PLAN_FILE = "reproduce.json"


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


def read_plan(path: Path = PLAN_YAML) -> dict:
    """The plan file: ``steps`` (name, config, overrides) and ``profiles`` (name -> overrides).

    ``ValueError`` naming the file for a step without a name or config, or whose config
    does not end in a registered experiment's name."""
    # libyaml's parser where PyYAML has it: the same objects, about 10x faster (the report
    # and the tests read the plan often)
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    plan = yaml.load(Path(path).read_text(encoding="utf-8"), Loader=loader) or {}  # noqa: S506
    steps, profiles = plan.get("steps"), plan.get("profiles")
    if not isinstance(steps, list) or not isinstance(profiles, dict) or not profiles:
        raise ValueError(f"{path}: expected a list 'steps' and a mapping 'profiles'")
    for index, step in enumerate(steps):
        if not isinstance(step, dict) or not {"name", "config"} <= set(step):
            raise ValueError(f"{path}: step {index} needs a 'name' and a 'config', found {step!r}")
        experiment = Path(step["config"]).name
        if experiment not in experiments():
            raise ValueError(f"{path}: step {step['name']!r} runs config {step['config']!r}, "
                             f"whose name is no experiment of {sorted(experiments())}")
    return plan


def _flat(overrides) -> list[str]:
    """Overrides with nested lists (YAML anchors such as ``*absolute_reg``) flattened."""
    return [str(o) for item in overrides
            for o in (item if isinstance(item, list) else [item])]


def profiles(path: Path = PLAN_YAML) -> tuple[str, ...]:
    """The profile names of the plan file (``full`` first)."""
    return tuple(read_plan(path)["profiles"])


def plan(profile: str = "full", extra: Sequence[str] = (), repeats: int | None = None,
         path: Path = PLAN_YAML) -> list[Step]:
    """The steps of ``profile``: each step's config and overrides, then the profile's
    overrides, ``repeats=N`` on experiments that repeat (when ``repeats`` is given), then
    ``extra``."""
    content = read_plan(path)
    if profile not in content["profiles"]:
        raise ValueError(f"profile must be one of {list(content['profiles'])}, "
                         f"found {profile!r}")
    profile_overrides = tuple(_flat(content["profiles"][profile] or ()))
    steps = []
    registry = experiments()
    for step in content["steps"]:
        experiment = Path(step["config"]).name
        count = (f"repeats={int(repeats)}",) if (
            repeats is not None and registry[experiment].repeated) else ()
        steps.append(Step(str(step["name"]), experiment, (
            f"experiment={step['config']}", *_flat(step.get("overrides") or ()),
            *profile_overrides, *count, *extra)))
    return steps


def run_step_subprocess(step: Step, folder: Path) -> int:
    """Run ``step`` with the console script in a child process; returns its exit code."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    args = [sys.executable, "-m", "hsmm_study.cli", *step.overrides,
            f"hydra.run.dir={folder.as_posix()}"]
    return subprocess.run(args, cwd=REPO_ROOT, env=env, check=False).returncode


def run_plan(results_dir: Path = DEFAULT_RESULTS_DIR, profile: str = "full", *,
             extra: Sequence[str] = (), fresh: bool = False,
             runner: Callable[[Step, Path], int] = run_step_subprocess,
             only: Sequence[str] | None = None, repeats: int | None = None) -> dict:
    """Run the steps of ``plan(profile, extra, repeats)`` into ``results_dir``; returns the
    record written to ``reproduce.json``. A step that fails is recorded as ``failed`` and
    the others still run; ``only`` restricts the run to the named steps."""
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
    return record
