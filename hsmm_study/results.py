"""Tidy results, run manifests, atomic writes, and collecting a multirun folder.

A job's output folder is *complete* when it holds ``results.csv`` and a ``manifest.json``
whose ``results_sha256`` matches that file. The manifest is written last, so a job that
was interrupted at any point never looks complete; :func:`is_complete` is what the CLI's
resume and :func:`collect` rely on. The manifest also records the job's command-line
overrides and a fingerprint (size, SHA-256) of every input data file: :func:`collect`
labels results with the overrides of the manifest written with them (never with Hydra's
``.hydra/overrides.yaml``, which a later run into the same folder rewrites), and
:func:`changed_inputs` tells resume that the data changed since.

A folder has one writer at a time (:func:`run_lock`, an ``O_EXCL`` lock file naming its
holder), and a run writes its files into a staging folder first: :func:`publish_run` moves
them into place and writes the manifest last, listing every file with its SHA-256, so a
folder is complete only with all of its files from one run.
"""

from __future__ import annotations

import glob
import hashlib
import io
import json
import logging
import os
import platform
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas loads where tables are written: the console script starts faster
    import pandas as pd

import yaml

logger = logging.getLogger(__name__)

#: Columns every results table starts with; experiment keys follow.
RESULT_COLUMNS = ("run_id", "seed", "dataset", "interaction", "metric", "value")
RESULTS_FILE = "results.csv"
#: Columns of older versions and what replaced them: a table holding one was written before
#: the rename, and reading it fails with this hint instead of a column that means two things.
RENAMED_COLUMNS = {
    "model": "'approach' (model_comparison, noise_test), 'model_kind' (one configured model "
             "kind), 'item' (study_analysis) or no column (pepper_trials: 'controller')",
    "baseline": "'against' (the level a paired test compares with)",
}
MANIFEST_FILE = "manifest.json"
#: The lock file of a folder being written (:func:`run_lock`).
LOCK_FILE = ".hsmm-study.lock"
#: Prefix of a run's staging folder inside its output folder (:func:`staging_folder`).
STAGING_PREFIX = ".staging-"
#: The full list of a validation's problems, written into the output folder.
PROBLEMS_FILE = "problems.txt"
#: Distributions whose versions go into every manifest.
TRACKED_DISTRIBUTIONS = (
    "hsmm-study",
    "numpy",
    "scipy",
    "pandas",
    "statsmodels",
    "hydra-core",
    "omegaconf",
    "hydra-joblib-launcher",
    "hydra-submitit-launcher",
    "joblib",
    "matplotlib",
    "numba",
    "threadpoolctl",
    "pingouin",
    "pybullet",
)


def _file_mode() -> int:
    """The mode a plain ``open()`` would give a new file (0o666 less the umask)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    The file gets the usual permissions (``mkstemp``'s private 0o600 is widened to what the
    umask allows), so results can be shared like any other file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_csv(df: pd.DataFrame, path: Path) -> Path:
    """Write ``df`` as CSV (no index) atomically."""

    buffer = io.StringIO()
    df.to_csv(buffer, index=False)
    return atomic_write_text(path, buffer.getvalue())


def check_current_columns(columns, where: str) -> None:
    """Raise ValueError naming ``where`` when ``columns`` hold a :data:`RENAMED_COLUMNS` name."""
    old = [c for c in RENAMED_COLUMNS if c in columns]
    if old:
        renamed = "; ".join(f"'{c}' is now {RENAMED_COLUMNS[c]}" for c in old)
        raise ValueError(f"{where} has the column(s) {old} of an older version: {renamed}; "
                         "rerun the experiment with this version")


def check_results(df: pd.DataFrame) -> pd.DataFrame:
    """Validate a tidy results table and return it with the standard columns first."""
    import pandas as pd

    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"results must be a pandas DataFrame, found {type(df).__name__}")
    missing = [c for c in RESULT_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(
            f"results table lacks columns {missing}; expected {list(RESULT_COLUMNS)} "
            f"plus experiment keys, found {list(df.columns)}"
        )
    check_current_columns(df.columns, "results table")
    if not pd.api.types.is_numeric_dtype(df["value"]):
        raise ValueError(f"results column 'value' must be numeric, found dtype {df['value'].dtype}")
    extra = [c for c in df.columns if c not in RESULT_COLUMNS]
    return df.loc[:, [*RESULT_COLUMNS, *extra]]


def write_results(df: pd.DataFrame, output_dir: Path) -> Path:
    """Validate ``df`` and write it to ``output_dir/results.csv`` atomically."""
    return atomic_write_csv(check_results(df), Path(output_dir) / RESULTS_FILE)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def fingerprint(path: Path) -> dict:
    """``{"path", "size", "mtime_ns", "sha256"}`` of an input file (all but the path None
    when absent)."""
    path = Path(path)
    if not path.is_file():
        return {"path": str(path), "size": None, "mtime_ns": None, "sha256": None}
    stat = path.stat()
    return {"path": str(path), "size": stat.st_size, "mtime_ns": stat.st_mtime_ns,
            "sha256": _sha256(path)}


def _difference(before: Mapping, now: Mapping, keys=("size", "sha256")) -> str | None:
    """How the fingerprint ``now`` of a file differs from ``before`` in ``keys`` (None: not)."""
    path = now["path"]
    if now["sha256"] is None:
        return f"{path} no longer exists"
    if all(before.get(k) == now[k] for k in keys):
        return None
    mtime = ("mtime_ns" in keys and before.get("mtime_ns") != now["mtime_ns"])
    return (f"{path} changed (size {before.get('size')} -> {now['size']} bytes, "
            f"{'mtime changed, ' if mtime else ''}"
            f"sha256 {str(before.get('sha256'))[:12]} -> {now['sha256'][:12]})")


def changed_inputs(manifest: Mapping, inputs) -> list[str]:
    """How the input files ``inputs`` differ from the fingerprints in ``manifest`` (size and
    SHA-256): one phrase per changed, added, removed or missing file; ``[]`` when all are
    unchanged.

    A manifest without fingerprints (written before they were recorded) counts as
    changed when there are inputs: nothing vouches that they are the ones it used.
    """
    recorded = manifest.get("inputs")
    paths = [str(Path(p)) for p in inputs]
    if recorded is None:
        return [f"the manifest records no input fingerprints (inputs {paths})"] if paths else []
    old = {entry["path"]: entry for entry in recorded}
    changes = []
    for path in paths:
        before = old.pop(path, None)
        if before is None:
            changes.append(f"{path} is a new input")
            continue
        change = _difference(before, fingerprint(Path(path)))
        if change:
            changes.append(change)
    changes.extend(f"{path} is no longer an input" for path in old)
    return changes


class InputChangedError(ValueError):
    """An input file changed while a run read it."""


def check_inputs_unchanged(before) -> None:
    """``InputChangedError`` when a file of the fingerprints ``before`` (taken before the
    run read it) differs now in size, modification time or SHA-256."""
    changes = [c for c in (_difference(b, fingerprint(Path(b["path"])),
                                       ("size", "mtime_ns", "sha256")) for b in before) if c]
    if changes:
        raise InputChangedError(
            f"input changed during the run: {'; '.join(changes)}; the results may mix the "
            "old and the new data, so nothing is marked complete: run again once the file "
            "is no longer being written")


def git_commit(start: Path | None = None) -> tuple[str, str]:
    """The commit of the checkout holding ``start`` (default: this package), and a note.

    Returns ``("unknown", reason)`` outside a git checkout or without git.
    """
    commit, note, _ = git_state(start)
    return commit, note


#: The ``git_note`` of a run made from a checkout with uncommitted changes.
DIRTY_NOTE = "uncommitted changes present"


def git_state(start: Path | None = None,
              exclude: Path | None = None) -> tuple[str, str, bool | None]:
    """:func:`git_commit` and whether tracked files have uncommitted changes (None: unknown,
    outside a checkout); changes under ``exclude`` (e.g. a report's own folder, which
    building it rewrites) do not count."""
    folder = Path(start) if start is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD", "--show-toplevel"], cwd=folder,
                             capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError) as exc:
        return "unknown", f"git could not be run: {exc}", None
    if out.returncode != 0:
        return "unknown", "the package is not inside a git checkout", None
    commit, top = out.stdout.split("\n")[:2]
    args = ["git", "status", "--porcelain", "--untracked-files=no", "--", "."]
    if exclude is not None:
        base, skipped = Path(top).resolve(), Path(exclude).resolve()
        if skipped.is_relative_to(base) and skipped != base:
            args.append(f":(exclude){skipped.relative_to(base).as_posix()}")
    status = subprocess.run(args, cwd=top, capture_output=True, text=True, timeout=10,
                            check=False)
    if status.returncode != 0:
        return commit, "git status failed: the checkout's state is unknown", None
    dirty = bool(status.stdout.strip())
    return commit, DIRTY_NOTE if dirty else "clean checkout", dirty


def dependency_versions(names=TRACKED_DISTRIBUTIONS) -> dict[str, str]:
    """Installed versions of ``names`` ("not installed" for absent ones)."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _plain_config(cfg) -> dict:
    if cfg is None:
        return {}
    if isinstance(cfg, Mapping) and not hasattr(cfg, "_metadata"):
        return dict(cfg)
    from omegaconf import OmegaConf

    return OmegaConf.to_container(cfg, resolve=True)


def write_manifest(output_dir: Path, cfg, seed: int, wall_time: float, *,
                   inputs=(), overrides=None, files=()) -> Path:
    """Write ``manifest.json`` (the job's completion marker) after ``results.csv``.

    It records the resolved config, the seed, package and dependency versions, the git
    commit ("unknown" outside a checkout, with the reason; ``git_dirty`` true when tracked
    files had uncommitted changes, null when unknown), the wall time in seconds, the
    SHA-256 of ``results.csv`` and of every other file in ``files`` (paths relative to
    ``output_dir``; :func:`is_complete` checks them all), the command-line ``overrides`` of
    the job (None when not run from the command line) and the :func:`fingerprint` of every
    input: a path, or a fingerprint taken before the run read the file.
    """
    output_dir = Path(output_dir)
    results_path = output_dir / RESULTS_FILE
    if not results_path.is_file():
        raise ValueError(
            f"write_manifest needs {results_path} (write_results first); no such file"
        )
    commit, commit_note, dirty = git_state()
    manifest = {
        "complete": True,
        "seed": int(seed),
        "wall_time_s": float(wall_time),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "git_commit": commit,
        "git_note": commit_note,
        "git_dirty": dirty,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": dependency_versions(),
        "results_file": RESULTS_FILE,
        "results_sha256": _sha256(results_path),
        "overrides": None if overrides is None else [str(o) for o in overrides],
        "inputs": [dict(p) if isinstance(p, Mapping) else fingerprint(Path(p)) for p in inputs],
        "files": {Path(f).as_posix(): _sha256(output_dir / f) for f in files
                  if Path(f).as_posix() not in (RESULTS_FILE, MANIFEST_FILE)},
        "config": _plain_config(cfg),
    }
    text = json.dumps(manifest, indent=2, sort_keys=False, default=str)
    return atomic_write_text(output_dir / MANIFEST_FILE, text + "\n")


def read_manifest(output_dir: Path) -> dict | None:
    """The job's manifest, or None when absent or unreadable."""
    path = Path(output_dir) / MANIFEST_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        logger.warning("manifest %s is unreadable (%s); treating the job as incomplete", path, exc)
        return None


def is_complete(output_dir: Path) -> bool:
    """True when ``output_dir`` holds results and a manifest that vouches for them."""
    output_dir = Path(output_dir)
    manifest = read_manifest(output_dir)
    results_path = output_dir / RESULTS_FILE
    if manifest is None or not manifest.get("complete") or not results_path.is_file():
        return False
    if manifest.get("results_sha256") != _sha256(results_path):
        return False
    files = manifest.get("files") or {}  # older manifests vouch for results.csv only
    return all((output_dir / name).is_file() and _sha256(output_dir / name) == digest
               for name, digest in files.items())


def job_overrides(job_dir: Path, manifest: Mapping | None = None) -> list[str] | None:
    """The command-line overrides of a complete job: those its manifest recorded, or for a
    manifest written before overrides were recorded Hydra's ``.hydra/overrides.yaml``
    (None when neither exists)."""
    manifest = read_manifest(job_dir) if manifest is None else manifest
    if manifest is not None and manifest.get("overrides") is not None:
        return [str(o) for o in manifest["overrides"]]
    path = Path(job_dir) / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return None
    return [str(item) for item in yaml.safe_load(path.read_text(encoding="utf-8")) or []]


def _job_overrides(job_dir: Path) -> dict[str, str]:
    overrides = job_overrides(job_dir) or []
    parsed = {}
    for item in overrides:
        key, sep, value = str(item).partition("=")
        if sep:
            parsed[key.lstrip("+~")] = value
    return parsed


def collect(multirun_dir: Path) -> pd.DataFrame:
    """Merge the results of every complete job under ``multirun_dir`` into one table.

    Each job's command-line overrides (as its manifest recorded them, see
    :func:`job_overrides`) become columns named by the override key (e.g. ``model.reg``),
    and ``job`` holds the job folder relative to ``multirun_dir``. Incomplete jobs are
    skipped and counted in the log.
    """
    import pandas as pd

    multirun_dir = Path(multirun_dir)
    if not multirun_dir.is_dir():
        raise ValueError(f"collect expects a multirun folder; {multirun_dir} is not a folder")
    job_dirs = {p.parent for name in (RESULTS_FILE, MANIFEST_FILE)
                for p in multirun_dir.rglob(name)}
    job_dirs |= {p.parent.parent for p in multirun_dir.rglob(".hydra/overrides.yaml")}
    # a run's staging folder is part of its job, not a job
    job_dirs = {d for d in job_dirs if not any(part.startswith(STAGING_PREFIX)
                                               for part in d.relative_to(multirun_dir).parts)}
    tables, incomplete = [], []
    for job_dir in sorted(job_dirs):
        if not is_complete(job_dir):
            incomplete.append(job_dir)
            continue
        table = pd.read_csv(job_dir / RESULTS_FILE)
        check_current_columns(table.columns, str(job_dir / RESULTS_FILE))
        for key, value in _job_overrides(job_dir).items():
            if key in table.columns:
                key = f"override.{key}"
            table[key] = value
        table["job"] = job_dir.relative_to(multirun_dir).as_posix() or "."
        tables.append(table)
    if incomplete:
        logger.warning(
            "collect skipped %d incomplete job(s) under %s: %s",
            len(incomplete),
            multirun_dir,
            ", ".join(p.relative_to(multirun_dir).as_posix() for p in incomplete),
        )
    if not tables:
        raise ValueError(
            f"no complete job under {multirun_dir}: expected folders holding {RESULTS_FILE} "
            f"and {MANIFEST_FILE}, found {len(incomplete)} incomplete"
        )
    return pd.concat(tables, ignore_index=True, sort=False)


class RunFolderLocked(ValueError):
    """Another run holds the folder's lock (or a killed run left it behind)."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def lock_holder(lock: Path) -> dict | None:
    """The ``{"pid", "host", "since"}`` a lock file records (None: unreadable or empty)."""
    try:
        holder = json.loads(Path(lock).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return holder if isinstance(holder, dict) else None


def _locked_message(folder: Path, lock: Path) -> str:
    holder = lock_holder(lock)
    clear = f"delete it (rm '{lock}') and run again"
    if holder is None:
        return (f"run folder {folder} is locked by {lock}, which names no holder (a run "
                f"is starting, or one was killed while starting); if no run writes into "
                f"{folder}, {clear}")
    who = f"pid {holder.get('pid')} on host {holder.get('host')} since {holder.get('since')}"
    if holder.get("host") == socket.gethostname() and isinstance(holder.get("pid"), int) \
            and not _pid_alive(holder["pid"]):
        return (f"run folder {folder} has a stale lock {lock}: its holder ({who}) is no "
                f"longer running (killed, nothing of it is marked complete); {clear}")
    return (f"run folder {folder} is being written by another run ({who}; lock {lock}); "
            "wait for it to finish or run into another folder (hydra.run.dir=...)")


def _create_lock(lock: Path, holder: dict) -> None:
    """Create ``lock`` holding ``holder`` in one step: the record is written to a private
    file first and hard-linked into place (``FileExistsError`` when ``lock`` exists), so
    a lock never exists without its holder; where the file system has no hard links, the
    lock is created empty with ``O_EXCL`` and written next."""
    text = json.dumps(holder) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f"{lock.name}.", suffix=".tmp", dir=lock.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        try:
            os.chmod(tmp, _file_mode())
            os.link(tmp, lock)
            return
        except FileExistsError:
            raise
        except OSError:  # no hard links here (some network or FAT file systems), or the
            pass  # record was removed by the lock's holder (_remove_holder_records)
    finally:
        Path(tmp).unlink(missing_ok=True)
    fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, _file_mode())
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(text)


def _remove_holder_records(lock: Path) -> None:
    """Remove the private holder records (:func:`_create_lock`) a killed run left beside
    ``lock``; called by the lock's holder. A record another run is about to link loses
    nothing: that run finds its record gone, then the lock held, and is refused."""
    for record in lock.parent.glob(f"{glob.escape(lock.name)}.*.tmp"):
        record.unlink(missing_ok=True)


@contextmanager
def run_lock(folder: Path) -> Iterator[Path]:
    """Hold ``folder``'s lock (:data:`LOCK_FILE`, created holding this process's pid, host
    and start time, :func:`_create_lock`) while the block runs; removed after it, also on
    an error or Ctrl-C. :class:`RunFolderLocked` naming the folder and the holder when
    another run holds it; a lock whose holder is a dead process on this host is reported
    as stale, with how to clear it (it is never taken over silently). Holder records a
    killed run left in the folder are removed once the lock is held."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / LOCK_FILE
    holder = {"pid": os.getpid(), "host": socket.gethostname(),
              "since": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    try:
        _create_lock(lock, holder)
    except FileExistsError:
        raise RunFolderLocked(_locked_message(folder, lock)) from None
    try:
        _remove_holder_records(lock)
        yield lock
    finally:
        lock.unlink(missing_ok=True)


def staging_folder(output_dir: Path) -> Path:
    """A new, empty staging folder of this process inside ``output_dir``; the staging
    folders of earlier runs (killed ones: the caller holds the lock) are removed."""
    output_dir = Path(output_dir)
    for old in output_dir.glob(f"{STAGING_PREFIX}*"):
        shutil.rmtree(old, ignore_errors=True)
    staging = output_dir / f"{STAGING_PREFIX}{os.getpid()}"
    staging.mkdir(parents=True)
    return staging


def publish_run(staging: Path, output_dir: Path, cfg, seed: int, wall_time: float, *,
                inputs=(), overrides=None) -> Path:
    """Move every file of ``staging`` (results, tables, figures) into ``output_dir``, then
    write the manifest listing them (:func:`write_manifest`); returns its path.

    The old manifest goes first, so the folder is incomplete until the new one exists; a
    run that stops in between leaves a folder that is not complete, and a complete one
    holds only files whose SHA-256 its manifest recorded (all from this run)."""
    staging, output_dir = Path(staging), Path(output_dir)
    (output_dir / MANIFEST_FILE).unlink(missing_ok=True)
    moved = []
    for path in sorted(p for p in staging.rglob("*") if p.is_file()):
        relative = path.relative_to(staging)
        target = output_dir / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
        moved.append(relative)
    return write_manifest(output_dir, cfg, seed, wall_time, inputs=inputs,
                          overrides=overrides, files=moved)


class ProblemList(ValueError):
    """A validation that found several problems: ``summary`` (one line) and ``problems``
    (one line each); ``str()`` is the summary and the whole list. :meth:`write` puts the
    list into a folder's :data:`PROBLEMS_FILE`, whose path is then ``file``."""

    def __init__(self, summary: str, problems) -> None:
        self.summary, self.problems = summary, [str(p) for p in problems]
        self.file: Path | None = None
        super().__init__(f"{summary}:\n  " + "\n  ".join(self.problems))

    def __reduce__(self):  # picklable (a launcher's worker sends it back to the sweep)
        return (type(self), (self.summary, self.problems), {"file": self.file})

    def write(self, folder: Path) -> Path:
        """Write the list to ``folder/problems.txt`` (one problem a line)."""
        self.file = atomic_write_text(Path(folder) / PROBLEMS_FILE,
                                      "\n".join(self.problems) + "\n")
        return self.file

    def one_line(self) -> str:
        """The summary, the first problem and where the full list is."""
        if len(self.problems) == 1:
            return f"{self.summary}: {self.problems[0]}"
        where = (f"; all {len(self.problems)} in {self.file}" if self.file is not None
                 else f" (and {len(self.problems) - 1} more)")
        return f"{self.summary}; the first: {self.problems[0]}{where}"


class _StderrHandler(logging.StreamHandler):
    """A handler writing to the current ``sys.stderr`` (also after it was replaced)."""

    def __init__(self) -> None:
        super().__init__()

    @property
    def stream(self):
        import sys

        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # StreamHandler.__init__ sets it
        pass


def log_to_file(path: Path, verbose: bool = False) -> None:
    """Send INFO logging to the file ``path``; stderr gets warnings and errors only, or
    INFO too when ``verbose`` (the commands' ``--verbose``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    file = logging.FileHandler(path, encoding="utf-8")
    file.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    console = _StderrHandler()
    console.setLevel(logging.INFO if verbose else logging.WARNING)
    console.setFormatter(logging.Formatter("%(levelname)s %(message)s"))
    root = logging.getLogger()
    for handler in list(root.handlers):  # a second call (tests) replaces the first
        if getattr(handler, "_hsmm_study", False):
            root.removeHandler(handler)
            handler.close()
    for handler in (file, console):
        handler._hsmm_study = True
        root.addHandler(handler)
    root.setLevel(logging.INFO)
