"""Issue 22, runs and the command line: one writer per run folder, inputs that change during
a run, file-system errors, one-line errors, Ctrl-C, ``reproduce --only``, launcher jobs,
config values that were accepted and ignored. Each handled error is one ``error:`` line
(plus at most one ``hint:`` line) and exit code 2."""

from __future__ import annotations

import dataclasses
import errno
import json
import logging
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hsmm_study import cli
from hsmm_study import results as R
from hsmm_study.experiments import jobs
from tests.cli_runs import run_cli

REPO = Path(__file__).resolve().parents[1]
#: The cheapest job: one small fit per run.
CHEAP = ["experiment=model_inspection", "dataset.n_demos_per_interaction=3", "model.n_iter=3"]


def _env() -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return env


def _one_error(err: list[str]) -> str:
    """The ``error:`` line of stderr lines that hold one and at most one ``hint:`` line."""
    assert err and err[0].startswith("error: "), "\n".join(err)
    assert len(err) == 1 or (len(err) == 2 and err[1].startswith("hint: ")), err
    return err[0]


def _tidy_file(path: Path) -> Path:
    from hsmm_study.data.synthetic import generate_synthetic
    from hsmm_study.data.tidy import write_tidy

    write_tidy(generate_synthetic(n_demos_per_interaction=3, random_state=0), path)
    return path


def _tidy_overrides(csv: Path, leader: str | None = None) -> list[str]:
    leader = leader or "[" + ",".join(f"leader_right_wrist_{a}" for a in "xyz") + "]"
    follower = "[" + ",".join(f"follower_right_wrist_{a}" for a in "xyz") + "]"
    ignore = "[" + ",".join(f"{r}_{j}_{a}" for r in ("leader", "follower")
                            for j in ("right_shoulder", "right_elbow") for a in "xyz") + "]"
    return ["experiment=model_inspection", "model.n_iter=3", "dataset=tidy",
            f"dataset.path={csv}", f"dataset.leader={leader}", f"dataset.follower={follower}",
            f"dataset.ignore={ignore}", "dataset.rate_hz=30"]


def _files(folder: Path) -> set[str]:
    """The files of a run folder besides Hydra's own (``.hydra/``, the log)."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()
            and ".hydra" not in p.parts and p.suffix != ".log"}


# ---- 1. one writer per folder ------------------------------------------------------------

_HOLD_LOCK = textwrap.dedent("""
    import sys
    from hsmm_study.results import run_lock
    with run_lock(sys.argv[1]):
        print("locked", flush=True)
        sys.stdin.read()   # until the test closes stdin
""")


def test_a_run_into_a_folder_another_process_writes_exits_2_naming_folder_and_holder(
        tmp_path, monkeypatch, capsys):
    folder = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK, str(folder)], cwd=REPO,
                              env=_env(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
        assert code == 2
        line = _one_error(err)
        assert f"run folder {folder} is being written by another run" in line
        assert f"pid {holder.pid} on host {socket.gethostname()}" in line
        assert str(folder / R.LOCK_FILE) in line
        assert not _files(folder) - {R.LOCK_FILE}  # nothing of the refused run
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert not (folder / R.LOCK_FILE).exists()  # the holder released it


def test_a_second_run_never_finds_the_lock_without_its_holder(tmp_path, monkeypatch):
    """While the first run writes its holder record, a second run trying the folder is
    either refused naming that holder or finds no lock at all, never an empty lock (two
    runs started together into one folder got "names no holder" where the lock was
    created first and written next)."""
    folder = tmp_path / "run"
    real_fdopen, seen = os.fdopen, []

    class SecondRunWhileWriting:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            self.handle.__enter__()
            return self

        def __exit__(self, *exc):
            return self.handle.__exit__(*exc)

        def write(self, text):
            if not seen:
                seen.append("tried")
                try:
                    with R.run_lock(folder):
                        seen.append("took the free folder")
                except R.RunFolderLocked as refused:
                    seen.append(str(refused))
            return self.handle.write(text)

    def fdopen(fd, *args, **kwargs):
        handle = real_fdopen(fd, *args, **kwargs)
        return SecondRunWhileWriting(handle) if "w" in args[:1] else handle

    monkeypatch.setattr(R.os, "fdopen", fdopen)
    with R.run_lock(folder) as lock:
        assert R.lock_holder(lock)["pid"] == os.getpid()
    monkeypatch.undo()
    assert len(seen) == 2 and "names no holder" not in seen[1], seen
    assert not (folder / R.LOCK_FILE).exists()
    assert not [p.name for p in folder.iterdir()]  # no lock, no temporary record left


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_stale_lock_is_reported_with_how_to_clear_it(tmp_path, monkeypatch, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    folder = tmp_path / "run"
    folder.mkdir()
    lock = folder / R.LOCK_FILE
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(),
                                "since": "2026-12-24T00:00:00Z"}))
    code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 2
    line = _one_error(err)
    assert f"run folder {folder} has a stale lock {lock}" in line
    assert f"pid {dead.pid}" in line and f"rm '{lock}'" in line
    assert lock.exists() and not R.is_complete(folder)  # never taken over silently
    lock.unlink()  # what the message says
    code, _ = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 0 and R.is_complete(folder) and not lock.exists()


@pytest.mark.slow
def test_two_processes_into_one_folder_one_runs_the_other_exits_2_naming_the_lock(tmp_path):
    """The issue's reproducer: two ``model_inspection`` runs, ``model.reg=1e-2`` and
    ``1e-3``, into one ``hydra.run.dir`` at once."""
    folder = tmp_path / "run"
    # tol=0 runs every iteration: a fit of about 10 s (3000 took 2 s), so the runs overlap
    args = [*CHEAP[:2], "model.n_iter=15000", "model.tol=0", f"hydra.run.dir={folder}"]
    runs = {reg: subprocess.Popen([sys.executable, "-m", "hsmm_study.cli", *args,
                                   f"model.reg={reg}"], cwd=tmp_path, env=_env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for reg in ("1e-2", "1e-3")}
    outcome = {reg: (p.wait(timeout=600), p.stderr.read()) for reg, p in runs.items()}
    codes = sorted(code for code, _ in outcome.values())
    assert codes == [0, 2], outcome
    (winner,) = [reg for reg, (code, _) in outcome.items() if code == 0]
    (loser_err,) = [err for code, err in outcome.values() if code == 2]
    line = _one_error(loser_err.splitlines())
    assert f"run folder {folder} is being written by another run" in line
    assert str(folder / R.LOCK_FILE) in line
    manifest = R.read_manifest(folder)
    assert R.is_complete(folder) and manifest["config"]["model"]["reg"] == float(winner)
    written = {"durations.csv", "transition_matrix.csv", "model_inspection.png"}
    assert written <= set(manifest["files"])  # every file of the one run, by hash
    assert not (folder / R.LOCK_FILE).exists()


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_complete_folder_vouches_for_every_file_of_its_run(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "run"
    code, _ = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 0 and R.is_complete(folder)
    listed = set(R.read_manifest(folder)["files"])
    assert listed == _files(folder) - {R.RESULTS_FILE, R.MANIFEST_FILE}
    assert {"durations.csv", "model_inspection.png"} <= listed
    assert not list(folder.glob(f"{R.STAGING_PREFIX}*"))
    # a table of another run (the mix of two runs) makes the folder incomplete
    (folder / "durations.csv").write_text("state,duration\n0,1\n")
    assert not R.is_complete(folder)


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_failing_run_moves_nothing_into_the_folder(tmp_path, monkeypatch, capsys):
    entry = jobs.experiment("model_inspection")

    def run_then_fail(cfg, output_dir):
        entry.run(cfg, output_dir)  # its tables and figure are written ...
        raise ValueError("the experiment failed after writing its files")

    monkeypatch.setattr(jobs, "experiment", lambda name: dataclasses.replace(
        entry, run=run_then_fail))
    folder = tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 2 and "failed after writing" in _one_error(err)
    assert _files(folder) == set()  # ... into the staging folder, removed with it


# ---- 2. inputs changed during the run ----------------------------------------------------

@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_an_input_edited_during_the_run_fails_it_and_nothing_is_complete(
        tmp_path, monkeypatch, capsys):
    csv = _tidy_file(tmp_path / "demos.csv")
    entry = jobs.experiment("model_inspection")

    def run_and_edit(cfg, output_dir):
        table = entry.run(cfg, output_dir)  # the reader has read the file
        text = csv.read_text()
        csv.write_text(text.replace(",0.", ",1.", 1))  # the user saves an edit
        return table

    monkeypatch.setattr(jobs, "experiment", lambda name: dataclasses.replace(
        entry, run=run_and_edit))
    folder = tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, *_tidy_overrides(csv), f"hydra.run.dir={folder}")
    assert code == 2
    line = _one_error(err)
    assert f"input changed during the run: {csv} changed" in line
    assert "nothing is marked complete" in line
    assert not R.is_complete(folder) and not (folder / R.RESULTS_FILE).exists()


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_the_manifest_fingerprints_inputs_before_reading_and_says_git_dirty(
        tmp_path, monkeypatch, capsys):
    csv = _tidy_file(tmp_path / "demos.csv")
    before = R.fingerprint(csv)
    folder = tmp_path / "run"
    code, _ = run_cli(monkeypatch, capsys, *_tidy_overrides(csv), f"hydra.run.dir={folder}")
    assert code == 0
    manifest = R.read_manifest(folder)
    assert manifest["inputs"] == [before]
    assert before["mtime_ns"] == csv.stat().st_mtime_ns
    assert isinstance(manifest["git_dirty"], bool)  # the tests run in a checkout
    assert manifest["git_dirty"] == (manifest["git_note"] == "uncommitted changes present")


def test_git_dirty_is_null_outside_a_checkout(tmp_path):
    assert R.git_state(tmp_path) == ("unknown", "the package is not inside a git checkout",
                                     None)


# ---- 5. config values that were accepted and ignored -------------------------------------

#: Overrides whose value a job would have ignored or crashed on, and the line it prints.
REFUSED_VALUES = [
    (["+model.states_per_interaction.high_five=3"],
     "error: config key model.states_per_interaction names no interaction: high_five; the "
     "interactions are hand_wave, handshake, rocket_fist_bump, parachute_fist_bump"),
    (["experiment=regularisation", "experiment.regs=[]"],
     "error: config key experiment.regs must list at least one reg, found []"),
    (["experiment=classifier_accuracy", "experiment.fractions=[]"],
     "error: config key experiment.fractions must list at least one fraction, found []"),
    (["experiment=hyperparameters", "experiment.n_states_grid=[]"],
     "error: config key experiment.n_states_grid must list at least one number of states, "
     "found []"),
    (["features.leader_joints=[]"],
     "error: config key features.leader_joints must list at least one joint, found []"),
    (["experiment=model_comparison", "experiment.approaches=[]"],
     "error: config key experiment.approaches must list at least one approach, found []"),
    # 8. a value as the user typed it, not [<Approach.hmm: 'hmm'>]
    (["experiment=model_comparison", "experiment.approaches=[hmm,mean_trajectory]"],
     "error: config key experiment.approaches must include hsmm (every approach is compared "
     "with it), found [hmm, mean_trajectory]"),
    (["experiment=model_inspection", "experiment.plot_dims=[0]"],
     "error: config key experiment.plot_dims must list 2 follower dims (the ellipse plot's "
     "axes), found [0]"),
]


@pytest.mark.parametrize("args, expected", REFUSED_VALUES)
def test_a_config_value_that_would_be_ignored_or_crash_is_one_named_error(args, expected):
    """Refused by the check every job runs first, worded as the console script prints it;
    the script's path from there (exit code 2, one line, no results) is the next test."""
    from hsmm_study.config_rules import validate_config
    from tests.runs import compose_config

    with pytest.raises(ValueError) as caught:
        validate_config(compose_config(args))
    assert cli._problem_line(caught.value) == expected


def test_a_refused_config_value_exits_2_with_its_line_and_writes_no_results(
        tmp_path, monkeypatch, capsys):
    folder = tmp_path / "run"
    for args, expected in (REFUSED_VALUES[0], REFUSED_VALUES[-1]):
        code, err = run_cli(monkeypatch, capsys, *args, f"hydra.run.dir={folder}")
        assert code == 2
        assert _one_error(err) == expected
        assert not (folder / R.RESULTS_FILE).exists()


def test_an_override_that_does_not_parse_is_one_error_naming_it(monkeypatch, capsys):
    code, err = run_cli(monkeypatch, capsys, "model.reg=[1,")
    assert code == 2 and len(err) == 2
    assert err[0] == ("error: override 'model.reg=[1,' cannot be parsed: no viable "
                      "alternative at input '[1,'")
    assert err[1].startswith("hint: quote it for the shell")


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_reserved_column_as_leader_is_a_named_error(tmp_path, monkeypatch, capsys):
    csv = _tidy_file(tmp_path / "demos.csv")
    leader = "[frame," + ",".join(f"leader_right_wrist_{a}" for a in "xyz") + "]"
    code, err = run_cli(monkeypatch, capsys, *_tidy_overrides(csv, leader),
                        f"hydra.run.dir={tmp_path / 'run'}")
    assert code == 2
    assert _one_error(err).startswith("error: tidy dataset: dataset.leader names ['frame'], "
                                      "a column the format reserves")


# ---- 6. file-system errors ---------------------------------------------------------------

def _full_disk_run(tmp_path, monkeypatch, capsys, module, name, full) -> tuple[Path, str]:
    """The cheap run with ``module.name`` (an atomic write) failing with ENOSPC for the
    paths ``full(path)`` picks: (its folder, its ``error:`` line, exit code 2 checked)."""
    write = getattr(module, name)

    def write_or_fail(path, data):
        if full(Path(path)):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return write(path, data)

    monkeypatch.setattr(module, name, write_or_fail)
    folder = tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 2
    return folder, _one_error(err)


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_full_disk_while_writing_a_figure_is_one_line_and_nothing_complete(
        tmp_path, monkeypatch, capsys):
    from hsmm_study.plotting import style

    folder, line = _full_disk_run(tmp_path, monkeypatch, capsys, style, "atomic_write_bytes",
                                  lambda path: path.suffix == ".png")
    assert line.startswith("error: cannot write ") and "model_inspection.png" in line
    assert line.endswith(": No space left on device")
    assert not R.is_complete(folder) and _files(folder) == set()


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_a_full_disk_while_writing_the_manifest_is_one_line_and_nothing_complete(
        tmp_path, monkeypatch, capsys):
    folder, line = _full_disk_run(tmp_path, monkeypatch, capsys, R, "atomic_write_text",
                                  lambda path: path.name == R.MANIFEST_FILE)
    assert line == f"error: cannot write {folder / R.MANIFEST_FILE}: No space left on device"
    assert not R.is_complete(folder) and not (folder / R.MANIFEST_FILE).exists()
    assert not (folder / R.LOCK_FILE).exists()


def test_a_read_only_output_folder_is_one_line_naming_the_path(tmp_path, monkeypatch, capsys):
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    if os.geteuid() == 0:  # root writes anyway: a read-only file system's error instead
        mkdir = Path.mkdir

        def refuse(self, *args, **kwargs):
            if read_only in self.parents:
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
            return mkdir(self, *args, **kwargs)

        monkeypatch.setattr(Path, "mkdir", refuse)
    else:
        read_only.chmod(0o500)
    try:
        code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={read_only / 'run'}")
    finally:
        read_only.chmod(0o700)
    assert code == 2
    line = _one_error(err)
    assert line.startswith(f"error: cannot write {read_only / 'run'}")
    assert line.endswith(("Read-only file system", "Permission denied"))


# ---- 7. one line, Ctrl-C -----------------------------------------------------------------

def test_ctrl_c_exits_130_with_one_line_and_releases_the_lock(tmp_path, monkeypatch, capsys):
    entry = jobs.experiment("model_inspection")

    def interrupted(cfg, output_dir):
        raise KeyboardInterrupt

    monkeypatch.setattr(jobs, "experiment", lambda name: dataclasses.replace(
        entry, run=interrupted))
    folder = tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={folder}")
    assert code == 130
    assert err == [cli.INTERRUPTED_LINE]
    assert not (folder / R.LOCK_FILE).exists() and not R.is_complete(folder)


def test_ctrl_c_in_a_subcommand_exits_130(monkeypatch, capsys):
    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "collect", ("", "", interrupted))
    assert cli.main(["collect", "x"]) == 130
    assert capsys.readouterr().err.splitlines() == [cli.INTERRUPTED_LINE]


def test_the_warm_up_fits_log_at_debug(caplog, monkeypatch):
    from hsmm_study.experiments import runner

    monkeypatch.setattr(runner, "_WARMED", False)
    with caplog.at_level(logging.INFO):
        runner.warm_numba_cache()
    assert not [r for r in caplog.records if r.name.startswith("hsmm_study.models")]
    monkeypatch.setattr(runner, "_WARMED", False)
    with caplog.at_level(logging.DEBUG):
        runner.warm_numba_cache()
    fits = [r for r in caplog.records if "converged=" in r.getMessage()]
    assert fits and {r.levelname for r in fits} == {"DEBUG"}


# ---- 8. reproduce --only, launcher jobs --------------------------------------------------

@pytest.fixture
def planned(monkeypatch):
    """``reproduce``'s run_plan and report replaced by recorders."""
    from hsmm_study import reproduction
    from hsmm_study.report import build

    calls = []

    def run_plan(results, profile, **kwargs):
        calls.append(kwargs)
        return {"steps": []}

    monkeypatch.setattr(reproduction, "run_plan", run_plan)
    monkeypatch.setattr(build, "build_report", lambda *args: None)
    # a fresh process has no root handlers (earlier in-process runs left Hydra's)
    monkeypatch.setattr(logging.getLogger(), "handlers", [])
    yield calls
    for handler in logging.getLogger().handlers:  # the handlers reproduce added
        handler.close()


def test_overrides_after_only_are_overrides(planned, tmp_path, capsys):
    out = ["--results", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]
    assert cli.main(["reproduce", *out, "--only", "pepper_trials", "sim.max_test_demos=1"]) == 0
    assert planned[-1]["only"] == ["pepper_trials"]
    assert planned[-1]["extra"] == ["sim.max_test_demos=1"]
    assert cli.main(["reproduce", *out, "--only", "pepper_trials,noise_test"]) == 0
    assert planned[-1]["only"] == ["pepper_trials", "noise_test"]
    assert cli.main(["reproduce", *out, "--only", "pepper_trials", "noise_test"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == ("error: 'noise_test' is not an override (KEY=VALUE); several steps go "
                    "after --only as one comma-separated list: --only pepper_trials,noise_test")


def test_reproduce_logs_to_its_file_not_stderr_unless_verbose(planned, tmp_path, capsys):
    from hsmm_study import reproduction

    def run_plan(results, profile, **kwargs):
        logging.getLogger("hsmm_study.reproduction").info("[1/1] a step")
        return {"steps": []}

    reproduction.run_plan = run_plan  # the fixture's monkeypatch restores it
    logging.getLogger("hsmm_study.reproduction").setLevel(logging.NOTSET)
    args = ["reproduce", "--results", str(tmp_path / "runs"), "--out", str(tmp_path / "r")]
    assert cli.main(args) == 0
    assert "a step" not in capsys.readouterr().err
    assert "[1/1] a step" in (tmp_path / "runs" / "reproduce.log").read_text()
    assert cli.main([*args, "--verbose"]) == 0
    assert "[1/1] a step" in capsys.readouterr().err


def _submitit_error(kind: str, tmp_path: Path) -> Exception:
    """The errors submitit raises for a failed job, with the text it builds for them."""
    from submitit.core.utils import FailedJobError, UncompletedJobError

    logs = f"  - {tmp_path}/0_0_log.err\n  - {tmp_path}/0_0_log.out"
    trace = ('Traceback (most recent call last):\n  File "x.py", line 3, in run\n'
             '    raise ValueError("config key model.tol must be >= 0, found -1")\n'
             "ValueError: config key model.tol must be >= 0, found -1")
    if kind == "failed":
        return FailedJobError(f"Job (task=0) failed during processing with trace:\n"
                              f"----------------------\n{trace}\n----------------------\n"
                              f"You can check full logs with 'job.stderr(0)' and "
                              f"'job.stdout(0)'or at paths:\n{logs}")
    return UncompletedJobError(
        f"Job 123_0 (task: 0) with path {tmp_path}/123_0_result.pkl\nhas not produced any "
        f"output (state: FINISHED)\nError stream produced:\n----------------------------\n"
        f"error: config key model.tol must be >= 0, found -1\n{trace}")


@pytest.mark.parametrize("kind", ["failed", "uncompleted"])
def test_a_launcher_jobs_error_is_the_same_one_line(kind, tmp_path):
    lines = cli.error_lines(_submitit_error(kind, tmp_path))
    assert lines[0] == "error: config key model.tol must be >= 0, found -1"
    assert len(lines) <= 2 and all(line.startswith("hint: ") for line in lines[1:])


@pytest.mark.parametrize("kind", ["failed", "uncompleted"])
def test_a_launcher_jobs_error_leaving_hydra_is_one_line_exit_2(
        kind, tmp_path, monkeypatch, capsys):
    error = _submitit_error(kind, tmp_path)

    def failing_sweep(*args, **kwargs):
        raise error

    monkeypatch.setattr(cli, "_hydra_entry", failing_sweep)
    monkeypatch.setattr(sys, "argv", ["hsmm-study", "-m", "model.tol=-1"])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    assert cli.main() == 2
    assert _one_error(capsys.readouterr().err.splitlines()) == (
        "error: config key model.tol must be >= 0, found -1")


@pytest.mark.slow
def test_a_submitit_jobs_bad_input_is_one_line(tmp_path):
    sweep = tmp_path / "sweep"
    out = subprocess.run([sys.executable, "-m", "hsmm_study.cli", "-m",
                          "hydra/launcher=local_submitit", *CHEAP, "model.tol=-1",
                          f"hydra.sweep.dir={sweep}"], cwd=tmp_path, env=_env(),
                         capture_output=True, text=True, timeout=600, check=False)
    assert out.returncode == 2
    assert _one_error(out.stderr.splitlines()).startswith(
        "error: config key model.tol must be >= 0, found -1")


@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_collect_into_a_full_disk_is_one_line(tmp_path, monkeypatch, capsys):
    sweep = tmp_path / "sweep"
    code, _ = run_cli(monkeypatch, capsys, *CHEAP, f"hydra.run.dir={sweep / 'job'}")
    assert code == 0

    def full(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(R, "atomic_write_text", full)
    assert cli.main(["collect", str(sweep)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"error: cannot write {sweep / 'collected.csv'}: No space left on device"]
