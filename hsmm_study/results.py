"""Tidy results, run manifests, atomic writes, and collecting a multirun folder.

A job's output folder is *complete* when it holds ``results.csv`` and a ``manifest.json``
whose ``results_sha256`` matches that file. The manifest is written last, so a job that
was interrupted at any point never looks complete; :func:`is_complete` is what the CLI's
resume and :func:`collect` rely on. The manifest also records the job's command-line
overrides and a fingerprint (size, SHA-256) of every input data file: :func:`collect`
labels results with the overrides of the manifest written with them (never with Hydra's
``.hydra/overrides.yaml``, which a later run into the same folder rewrites), and
:func:`changed_inputs` tells resume that the data changed since.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import platform
import subprocess
import tempfile
import time
from collections.abc import Mapping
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
    """``{"path", "size", "sha256"}`` of an input file (size and hash None when absent)."""
    path = Path(path)
    if not path.is_file():
        return {"path": str(path), "size": None, "sha256": None}
    return {"path": str(path), "size": path.stat().st_size, "sha256": _sha256(path)}


def changed_inputs(manifest: Mapping, inputs) -> list[str]:
    """How the input files ``inputs`` differ from the fingerprints in ``manifest``: one
    phrase per changed, added, removed or missing file; ``[]`` when all are unchanged.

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
        now = fingerprint(Path(path))
        before = old.pop(path, None)
        if before is None:
            changes.append(f"{path} is a new input")
        elif now["sha256"] is None:
            changes.append(f"{path} no longer exists")
        elif (now["size"], now["sha256"]) != (before.get("size"), before.get("sha256")):
            changes.append(f"{path} changed (size {before.get('size')} -> {now['size']} bytes, "
                           f"sha256 {str(before.get('sha256'))[:12]} -> {now['sha256'][:12]})")
    changes.extend(f"{path} is no longer an input" for path in old)
    return changes


def git_commit(start: Path | None = None) -> tuple[str, str]:
    """The commit of the checkout holding ``start`` (default: this package), and a note.

    Returns ``("unknown", reason)`` outside a git checkout or without git.
    """
    folder = Path(start) if start is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return "unknown", f"git could not be run: {exc}"
    if out.returncode != 0:
        return "unknown", "the package is not inside a git checkout"
    commit = out.stdout.strip()
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=10,
        check=False,
    )
    dirty = status.returncode == 0 and bool(status.stdout.strip())
    return commit, "uncommitted changes present" if dirty else "clean checkout"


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
                   inputs=(), overrides=None) -> Path:
    """Write ``manifest.json`` (the job's completion marker) after ``results.csv``.

    It records the resolved config, the seed, package and dependency versions, the git
    commit ("unknown" outside a checkout, with the reason), the wall time in seconds, the
    SHA-256 of ``results.csv``, the command-line ``overrides`` of the job (None when not
    run from the command line) and the :func:`fingerprint` of every file in ``inputs``.
    """
    output_dir = Path(output_dir)
    results_path = output_dir / RESULTS_FILE
    if not results_path.is_file():
        raise ValueError(
            f"write_manifest needs {results_path} (write_results first); no such file"
        )
    commit, commit_note = git_commit()
    manifest = {
        "complete": True,
        "seed": int(seed),
        "wall_time_s": float(wall_time),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "git_commit": commit,
        "git_note": commit_note,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": dependency_versions(),
        "results_file": RESULTS_FILE,
        "results_sha256": _sha256(results_path),
        "overrides": None if overrides is None else [str(o) for o in overrides],
        "inputs": [fingerprint(Path(p)) for p in inputs],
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
    return manifest.get("results_sha256") == _sha256(results_path)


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
