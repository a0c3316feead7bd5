"""The ``hsmm-study`` console script.

``hsmm-study [OVERRIDES]`` composes ``conf/config.yaml`` (found beside the package, so it
works from any folder) and runs the job in Hydra's output folder
(:func:`hsmm_study.experiments.jobs.run_job`: the experiment's ``run``, then
``results.csv`` and ``manifest.json``), then prints a summary. A job whose folder already
holds complete results for the same config and unchanged input files is skipped
(resume); changed input files run it again (the old manifest is removed first, so the
folder never vouches for stale results); a different config is refused (exit code 2), so
a folder never holds results labelled with another run's settings. The subcommands
(:data:`COMMANDS`): ``collect MULTIRUN_DIR`` merges a sweep's results, ``report`` rebuilds
``reports/`` from collected runs, ``reproduce`` reruns every experiment that feeds the
report (``conf/reproduce/plan.yaml``, :mod:`hsmm_study.reproduction`) and ``study RATINGS
--out DIR`` is the short form of the user-study analysis. ``hsmm-study --help`` is one
screen built from ``conf/`` (:func:`help_text`).

Hydra reads ``sys.argv`` itself (:func:`main` never rewrites it). A bad override or value,
bad input, a file that cannot be written (read-only folder, full disk), a run folder
locked by another run and an error inside a launcher's job are each one ``error:`` line
(plus at most one ``hint:`` line) and exit code 2 (:func:`error_lines`): :func:`main` sets
Hydra's public switch ``HYDRA_FULL_ERROR=1`` for the call, so Hydra raises instead of
printing; set by the user, Hydra's full traceback is kept. Ctrl-C is one line and exit
code 130.
"""

from __future__ import annotations

import argparse
import difflib
import errno
import gc
import logging
import os
import re
import sys
import textwrap
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import (
    ConfigCompositionException,
    HydraException,
    MissingConfigException,
    OverrideParseException,
)
from hydra.experimental.callback import Callback
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from hsmm_study.config_rules import describe_validation_error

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


#: ``conf/`` beside the package, as :data:`hsmm_study.config.CONF_DIR` (a test keeps them
#: equal); named here so that ``--help`` does not import the schemas (and numpy).
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
#: The environment switch of full tracebacks (Hydra's own, public and documented).
FULL_ERROR_ENV = "HYDRA_FULL_ERROR"
TRACEBACK_HINT = f"hint: {FULL_ERROR_ENV}=1 hsmm-study ... shows the full traceback"
#: Exit code of a run stopped with Ctrl-C (128 + SIGINT, as a shell reports it).
INTERRUPTED = 130
INTERRUPTED_LINE = "error: interrupted (Ctrl-C); nothing unfinished is marked complete"

#: True while :func:`main` turns errors into one line (the user did not set HYDRA_FULL_ERROR).
_one_line_errors = False


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def os_error_line(exc: OSError) -> str:
    """``error: cannot write PATH: REASON`` for a file-system error (read-only folder, full
    disk, ...), naming the path and the reason without Python's ``[Errno N]``."""
    reason = exc.strerror or errno.errorcode.get(exc.errno or 0, type(exc).__name__)
    path = exc.filename if exc.filename is not None else "a file"
    verb = ("write" if exc.errno in (errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES,
                                     errno.EPERM, errno.EFBIG) else "use")
    return f"error: cannot {verb} {path}: {reason}"


def _problem_line(exc: BaseException) -> str:
    """``error: ...`` for bad input: a list of problems as its summary, first problem and file."""
    from hsmm_study.results import ProblemList  # lazily: results imports yaml

    if isinstance(exc, ProblemList):
        return f"error: {_one_line(exc.one_line())}"
    return f"error: {_one_line(exc)}"


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_entry(cfg: DictConfig) -> None:
    try:
        _run_configured(cfg)
    except (ValueError, TypeError, OSError) as exc:  # bad input, a full disk: one line
        if not _one_line_errors or isinstance(exc, HydraException):
            raise
        # here, not in main(): Hydra would first print "Error executing job with overrides"
        lines = [os_error_line(exc)] if isinstance(exc, OSError) else [
            _problem_line(exc), TRACEBACK_HINT]
        print("\n".join(lines), file=sys.stderr)
        sys.exit(2)


def _run_configured(cfg: DictConfig) -> None:
    # lazily: the experiments load pandas and the models; ``hsmm-study --help`` starts fast
    import pandas as pd

    from hsmm_study.data.loading import dataset_units
    from hsmm_study.experiments.jobs import experiment, run_job, summary_table
    from hsmm_study.results import MANIFEST_FILE, RESULTS_FILE

    hydra_cfg = HydraConfig.get()
    output_dir = Path(hydra_cfg.runtime.output_dir)
    results = run_job(cfg, output_dir, overrides=list(hydra_cfg.overrides.task))
    if results is None:
        print(f"{cfg.experiment.name}: already complete in {output_dir} (skipped)")
        return
    with pd.option_context("display.width", 120, "display.max_rows", 60,
                           "display.float_format", "{:.4g}".format):
        unit = dataset_units(cfg.dataset) if cfg.get("dataset") is not None else ""
        table = summary_table(experiment(cfg.experiment.name), results, unit)
        print(table.to_string(index=False))
    print(f"\n{cfg.experiment.name}: results in {output_dir / RESULTS_FILE}, "
          f"manifest in {output_dir / MANIFEST_FILE}")


def _is_schema(path: str) -> bool:
    """A structured-config schema's name (``*_schema``, or under ``schema/``), never a choice."""
    return any(part == "schema" or part.endswith("_schema") for part in path.split("/"))


def config_groups() -> dict[str, str | None]:
    """Group -> its default option, from the defaults list of ``conf/config.yaml``."""
    import yaml  # lazily: only --help and the error messages read the YAML

    defaults = yaml.safe_load((CONF_DIR / "config.yaml").read_text(encoding="utf-8"))
    groups: dict[str, str | None] = {}
    for entry in defaults.get("defaults", []):
        if isinstance(entry, dict):
            ((key, value),) = entry.items()
            group = key.split()[-1].strip("/")  # "optional study", "override hydra/launcher"
            if not _is_schema(group):
                groups[group] = value
    return groups


def group_options(group: str, also=()) -> list[str]:
    """The options of config ``group``: its YAML files under ``conf/`` (``report/x`` for
    a subfolder's), plus ``also`` (e.g. Hydra's own launchers), without schemas."""
    folder = CONF_DIR / group
    found = {p.relative_to(folder).with_suffix("").as_posix() for p in folder.rglob("*.yaml")}
    return sorted(o for o in found | set(also) if not _is_schema(o))


def _shown(options: list[str], default: str | None = None) -> str:
    """Options for a listing: a subfolder's as ``report/...``; ``*`` marks the default."""
    top = [f"{o}*" if o == default else o for o in options if "/" not in o]
    folders = sorted({o.split("/")[0] for o in options if "/" in o})
    return ", ".join(top + [f"{f}/..." for f in folders])


def _missing_option(exc: MissingConfigException) -> str:
    """``dataset=nusi``: the group, the option, the nearest options and the real ones."""
    missing = str(exc.missing_cfg_file)
    groups = sorted(config_groups(), key=len, reverse=True)
    group = next((g for g in groups if missing.startswith(f"{g}/")), missing.rpartition("/")[0])
    option = missing[len(group) + 1:]
    # Hydra's own groups (hydra/launcher: basic, joblib, ...) are partly outside conf/
    options = group and group_options(
        group, (exc.options or ()) if group.startswith("hydra/") else ())
    if not options:  # not a group's option (e.g. the primary config)
        return _one_line(exc)
    close = difflib.get_close_matches(option, options, n=2)
    guess = f" (did you mean {' or '.join(close)}?)" if close else ""
    return f"config group {group} has no option {option!r}{guess}; options: {_shown(options)}"


def error_lines(exc: BaseException) -> list[str]:
    """The ``error:`` line (and at most one ``hint:`` line) of an error Hydra raised for
    the command line, or of bad input: a missing group option, an unknown key, a value
    outside its field's type or words
    (:func:`hsmm_study.config_rules.describe_validation_error`)."""
    cause = exc.__cause__
    if isinstance(exc, OverrideParseException):
        return [f"error: override {exc.override!r} cannot be parsed: "
                f"{_one_line(exc.message).split('; See ')[0]}",
                "hint: quote it for the shell, e.g. 'model.reg=1e-3' or "
                "'experiment.regs=[1e-2,1e-3]' (https://hydra.cc/docs/advanced/"
                "override_grammar/basic)"]
    if isinstance(exc, OSError) and not isinstance(exc, HydraException):  # not a missing option
        return [os_error_line(exc)]
    job_error = _launcher_job_error(exc)
    if job_error is not None:
        return job_error
    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        return [f"error: {_missing_option(exc)}"]
    if isinstance(exc, ConfigCompositionException) and isinstance(cause, OmegaConfBaseException) \
            and cause.full_key:
        return [f"error: {describe_validation_error(cause)}"]
    if isinstance(exc, OmegaConfBaseException) and exc.full_key:
        return [f"error: {describe_validation_error(exc)}"]
    text = _one_line(exc) + (f": {_one_line(cause)}" if cause is not None else "")
    return [f"error: {text}", TRACEBACK_HINT]


#: The last line of a job's traceback or its own ``error:`` line, in a launcher's error.
_JOB_ERROR = re.compile(r"^(?:error: (?P<line>.+)|(?:\w+\.)*(?:ValueError|TypeError|"
                        r"\w*OSError|\w+Error\w*): (?P<exc>.+))$")


def _launcher_job_error(exc: BaseException) -> list[str] | None:
    """The ``error:`` line of a job that failed inside a launcher's worker (submitit's
    ``UncompletedJobError``/``FailedJobError`` carry the job's stderr or traceback as text):
    the job's own ``error:`` line, else the last exception line of its traceback; None
    for another exception."""
    if not any(c.__name__ == "UncompletedJobError" for c in type(exc).__mro__):
        return None
    lines = [line.strip() for line in str(exc).splitlines()]
    found = [m for m in map(_JOB_ERROR.match, lines) if m]
    logs = [line.removeprefix("- ") for line in lines if line.startswith("- ")]
    hint = [f"hint: the job's logs: {' and '.join(logs)}"] if logs else []
    if not found:
        return [f"error: a launcher job failed: {lines[0] if lines else type(exc).__name__}",
                *hint]
    own = [m for m in found if m["line"]]
    return [f"error: {(own or found)[-1]['line'] or (own or found)[-1]['exc']}", *hint]


def collect_main(argv: list[str]) -> int:
    """``hsmm-study collect MULTIRUN_DIR [--output FILE]``."""
    from hsmm_study.results import atomic_write_csv, collect

    parser = argparse.ArgumentParser(prog="hsmm-study collect",
                                     description=COMMANDS["collect"][1])
    parser.add_argument("multirun_dir", type=Path)
    parser.add_argument("--output", type=Path, default=None,
                        help="where to write the merged CSV (default MULTIRUN_DIR/collected.csv)")
    args = parser.parse_args(argv)
    output = args.output or args.multirun_dir / "collected.csv"
    try:
        table = collect(args.multirun_dir)
        atomic_write_csv(table, output)
    except ValueError as exc:  # a wrong or empty folder: a message, not a traceback
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a read-only folder, a full disk
        print(os_error_line(exc), file=sys.stderr)
        return 2
    print(f"collected {len(table)} rows from {table['job'].nunique()} jobs into {output}")
    return 0


def _comma_list(text: str) -> list[str]:
    """``a,b`` -> ``["a", "b"]`` (``--only``'s value)."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected STEP[,STEP...], found {text!r}")
    return names


def reproduce_main(argv: list[str]) -> int:
    """``hsmm-study reproduce``: run the report's plan (``conf/reproduce/plan.yaml``), then
    rebuild the report from its runs."""
    from hsmm_study import reproduction  # lazily: it imports the experiment registry

    parser = argparse.ArgumentParser(prog="hsmm-study reproduce",
                                     description=COMMANDS["reproduce"][1])
    parser.add_argument("--results", type=Path, default=None,
                        help="folder for the runs (relative to the working directory, like "
                             "--out; default outputs/reproduce in the repository)")
    parser.add_argument("--out", type=Path, default=Path("reports"),
                        help="report folder (relative to the working directory, unlike "
                             "--results; default %(default)s)")
    parser.add_argument("--profile", choices=reproduction.profiles(), default="full")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the steps' folders first (recompute everything)")
    parser.add_argument("--only", type=_comma_list, action="extend", default=None,
                        metavar="STEP[,STEP...]",
                        help="run only these steps (a comma-separated list)")
    parser.add_argument("--repeats", type=int, default=None,
                        help="repeats of the repeated experiments (default: the plan's)")
    parser.add_argument("--verbose", action="store_true",
                        help="log the steps on stderr too (always in RESULTS/reproduce.log)")
    parser.add_argument("overrides", nargs="*", help="extra overrides for every step")
    args = parser.parse_args(argv)
    words = [o for o in args.overrides if "=" not in o and not o.startswith("~")]
    if words:  # ``--only a b``: b is not an override
        steps = ",".join([*(args.only or []), *words])
        print(f"error: {words[0]!r} is not an override (KEY=VALUE); several steps go after "
              f"--only as one comma-separated list: --only {steps}", file=sys.stderr)
        return 2
    # as given on the command line: relative to where the user is, not to the checkout
    results = (reproduction.DEFAULT_RESULTS_DIR if args.results is None
               else Path.cwd() / args.results)
    absolute = results if results.is_absolute() else reproduction.REPO_ROOT / results
    from hsmm_study.results import log_to_file

    try:
        log_to_file(absolute / "reproduce.log", args.verbose)
        record = reproduction.run_plan(results, args.profile, extra=args.overrides,
                                       fresh=args.fresh, only=args.only, repeats=args.repeats)
    except ValueError as exc:  # a bad option or input: one line, as the other commands
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(os_error_line(exc), file=sys.stderr)
        return 2
    from hsmm_study.report.build import build_report  # lazily: matplotlib, pandas

    build_report(absolute, args.out)
    failed = [s["name"] for s in record["steps"] if s["status"] == "failed"]
    if failed:
        logging.getLogger(__name__).error(
            "steps failed: %s (the report says which results are missing)", failed)
        return 1
    return 0


def _report_main(argv: list[str]) -> int:
    from hsmm_study.report.build import main as report_main

    return report_main(argv)


def _study_main(argv: list[str]) -> int:
    from hsmm_study.study.pipeline import main as study_main

    return study_main(argv)


#: The subcommands: name -> (arguments, one-line description, entry point).
COMMANDS = {
    "collect": ("MULTIRUN_DIR", "Merge the results of every complete job of a multirun folder.",
                collect_main),
    "report": ("[RESULTS_DIR]", "Rebuild reports/ from the collected runs.", _report_main),
    "study": ("RATINGS --out DIR", "The user-study analysis of questionnaire CSVs.",
              _study_main),
    "reproduce": ("", "Rerun the steps of conf/reproduce/plan.yaml, rebuild the report.",
                  reproduce_main),
}


def help_text(width: int = 88) -> str:
    """``hsmm-study --help``: usage, the subcommands, the experiments and the config groups
    with their options (read from ``conf/``, no schemas), and where the full config is."""
    groups = config_groups()
    experiments = group_options("experiment")
    commands = {f"{name} {args}".strip(): text for name, (args, text, _) in COMMANDS.items()}
    pad = max(map(len, commands)) + 2

    def wrapped(text: str, indent: str = "  ") -> list[str]:
        return textwrap.wrap(text, width, initial_indent=indent, subsequent_indent=indent)

    lines = [
        "usage: hsmm-study [KEY=VALUE ...] [-m] [--cfg job] [--hydra-help]",
        "       hsmm-study COMMAND [-h] ...",
        "",
        "Runs the experiment the overrides configure (-m: a sweep over comma-separated",
        "values), e.g.  hsmm-study experiment=model_comparison dataset=nuisi model.reg=1e-3",
        "",
        "commands:",
        *(f"  {usage.ljust(pad)}{text}" for usage, text in commands.items()),
        "",
        "experiments (experiment=NAME, conf/experiment/; * the default):",
        *wrapped(_shown([o for o in experiments if "/" not in o], groups.get("experiment"))),
    ]
    for folder in sorted({o.split("/")[0] for o in experiments if "/" in o}):
        lines += wrapped(f"{folder}/NAME: the same experiments with the settings of "
                         f"conf/experiment/{folder}/")
    lines += ["", "config groups (GROUP=OPTION; * the default):"]
    others = {g: d for g, d in groups.items() if g != "experiment"}
    gpad = max(map(len, others), default=0) + 2
    for group, default in others.items():
        options = group_options(group, [default] if default else [])
        lines += textwrap.wrap(_shown(options, default), width,
                               initial_indent=f"  {group.ljust(gpad)}",
                               subsequent_indent=" " * (gpad + 2))
    lines += [
        "",
        "every key and its value: hsmm-study [OVERRIDES] --cfg job; Hydra's own flags:",
        "hsmm-study --hydra-help. A bad override is one error line (exit code 2);",
        f"{FULL_ERROR_ENV}=1 hsmm-study ... shows the full traceback.",
    ]
    return "\n".join(lines)


def _run_hydra() -> int:
    """The Hydra path, on the real ``sys.argv``: one ``error:`` line and exit code 2 for a
    bad override or value unless the user set HYDRA_FULL_ERROR=1."""
    global _one_line_errors
    from hsmm_study.config import register_configs  # lazily: the schemas import numpy

    register_configs()
    if os.environ.get(FULL_ERROR_ENV) == "1":  # the user's: Hydra's own full traceback
        _hydra_entry()
        return 0
    os.environ[FULL_ERROR_ENV] = "1"  # Hydra raises instead of printing and exiting 1
    _one_line_errors = True
    try:
        _hydra_entry()
    except (HydraException, OmegaConfBaseException, ValueError, TypeError, OSError) as exc:
        print("\n".join(error_lines(exc)), file=sys.stderr)
        return 2
    except RuntimeError as exc:  # a launcher's failed job (submitit), else a bug: re-raised
        lines = _launcher_job_error(exc)
        if lines is None:
            raise
        print("\n".join(lines), file=sys.stderr)
        return 2
    except SystemExit as stop:  # a job's one-line error, argparse's usage error
        if isinstance(stop.code, int):
            return stop.code
        raise
    finally:
        os.environ.pop(FULL_ERROR_ENV, None)
        _one_line_errors = False
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point: a subcommand of :data:`COMMANDS`, the help, or Hydra.

    Hydra reads ``sys.argv`` itself, so an ``argv`` other than ``sys.argv[1:]`` may only
    name a subcommand or ``--help`` (``ValueError`` otherwise).
    """
    gc.freeze()  # the start-up's objects: the cyclic collector's full passes skip them
    try:
        return _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:
        print(INTERRUPTED_LINE, file=sys.stderr)
        return INTERRUPTED


def _main(args: list[str]) -> int:
    if args and args[0] in COMMANDS:
        return COMMANDS[args[0]][2](args[1:])
    if not (CONF_DIR / "config.yaml").is_file():
        print(f"error: the config folder {CONF_DIR} is missing; hsmm-study runs from a "
              "checkout installed with `pip install -e .`", file=sys.stderr)
        return 2
    if "-h" in args or "--help" in args:
        print(help_text())
        return 0
    if args != sys.argv[1:]:
        raise ValueError(f"main({args!r}): Hydra reads the overrides from sys.argv, which holds "
                         f"{sys.argv[1:]!r}; call main() with them in sys.argv (only a "
                         f"subcommand, one of {sorted(COMMANDS)}, or --help takes argv)")
    if "--debug" in args:
        print(f"error: --debug is not an option\n{TRACEBACK_HINT}", file=sys.stderr)
        return 2
    return _run_hydra()


if __name__ == "__main__":
    sys.exit(main())
