"""The tidy format for anybody's own recordings: one row per frame.

Required columns ``demo_id, interaction, frame``; optional ``split`` (train, test or
empty); then numeric columns, of which the dataset config names the leader's and the
follower's (no follower columns: leader-only data). Within a demonstration the frames are
the integers 0..T-1 (any row order), the interaction and split are constant. A ``leader_``
or ``follower_`` prefix is removed from the column names the demonstrations carry (so
``leader_right_wrist_x`` becomes ``right_wrist_x``). Every violation is a ValueError naming
the file and its line (CSV, the header being line 1) or row (Parquet): unknown or missing
columns, a wrong field count (e.g. a truncated last line), non-numeric or missing values,
duplicate (demo_id, frame) rows, non-contiguous frames, conflicting labels, unknown
interaction names. Nothing is repaired or dropped. A file that ends without a newline
gets a warning naming its last line: a cut inside the last number keeps the field count,
so the row is read as written.
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hsmm_study.data.core import Dataset, Demonstration, check_min_length, normalise_interaction
from hsmm_study.results import atomic_write_text

logger = logging.getLogger(__name__)

REQUIRED_COLUMNS = ("demo_id", "interaction", "frame")
OPTIONAL_COLUMNS = ("split",)


def _read_csv_strict(path: Path) -> tuple[pd.DataFrame, np.ndarray]:
    with path.open(newline="", encoding="utf-8-sig") as handle:  # Excel writes a BOM
        text = handle.read()
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise ValueError(f"{path}: empty file; expected a header with {REQUIRED_COLUMNS}")
    header = [name.strip() for name in rows[0]]
    body, lines = [], []
    for number, row in enumerate(rows[1:], start=2):
        if not row:
            raise ValueError(f"{path} line {number}: empty line")
        if len(row) != len(header):
            last = number == len(rows) and not text.endswith("\n")
            hint = " (truncated last line: the file ends without a newline)" if last else ""
            raise ValueError(
                f"{path} line {number}: {len(row)} fields; the header has {len(header)}{hint}"
            )
        body.append(row)
        lines.append(number)
    if body and not text.endswith("\n"):
        logger.warning(
            "%s line %d: the file ends without a newline; the row was read as written, but "
            "if the file was cut off its last value may be incomplete", path, lines[-1]
        )
    duplicated = {name for name in header if header.count(name) > 1}
    if duplicated:
        raise ValueError(f"{path} line 1: duplicate column names {sorted(duplicated)}")
    return pd.DataFrame(body, columns=header, dtype=object), np.array(lines)


def _read_parquet(path: Path) -> tuple[pd.DataFrame, np.ndarray]:
    try:
        frame = pd.read_parquet(path)
    except ImportError as error:
        raise ValueError(
            f"{path}: reading Parquet needs pyarrow or fastparquet, which is not installed "
            f"({error}); install one or use CSV"
        ) from error
    return frame.astype(object).where(frame.notna(), None), np.arange(len(frame))


def _strip_role(name: str) -> str:
    for prefix in ("leader_", "follower_"):
        if name.startswith(prefix):
            return name[len(prefix) :]
    return name


def read_tidy(
    path: str | Path,
    leader: Sequence[str],
    follower: Sequence[str] = (),
    rate_hz: float = 30.0,
    name: str = "tidy",
    min_length: int = 2,
    ignore: Sequence[str] = (),
) -> Dataset:
    """Read a tidy CSV or Parquet file into a :class:`Dataset` (see the module docstring).

    Every column must be required, optional, leader, follower or named in ``ignore``
    (e.g. the follower columns when classifying from the leader alone); any other column
    is an error, so a misspelt name never passes silently.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(
            f"tidy file not found: {path.resolve()}; expected a CSV or Parquet file with "
            f"columns {REQUIRED_COLUMNS} + numeric columns"
        )
    leader, follower = list(leader), list(follower)
    if not leader:
        raise ValueError("tidy dataset: leader must name at least one column, found []")
    overlap = set(leader) & set(follower)
    if overlap:
        raise ValueError(f"tidy dataset: columns {sorted(overlap)} are both leader and follower")
    parquet = path.suffix.lower() in (".parquet", ".pq")
    table, lines = _read_parquet(path) if parquet else _read_csv_strict(path)
    unit = "row" if parquet else "line"

    def at(index: int) -> str:
        return f"{path} {unit} {int(lines[index])}"

    columns = list(table.columns)
    missing = [c for c in (*REQUIRED_COLUMNS, *leader, *follower) if c not in columns]
    if missing:
        raise ValueError(f"{path}: missing required columns {missing}; found {columns}")
    ignore = list(ignore)
    absent = [c for c in ignore if c not in columns]
    if absent:
        raise ValueError(f"{path}: ignore names columns {absent} that the file lacks; "
                         f"found {columns}")
    used = [c for c in ignore if c in (*REQUIRED_COLUMNS, *leader, *follower)]
    if used:
        raise ValueError(f"{path}: ignore names columns {used} that are required, leader "
                         "or follower columns")
    known = (set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS) | set(leader) | set(follower)
             | set(ignore))
    unknown = [c for c in columns if c not in known]
    if unknown:
        raise ValueError(
            f"{path}: unknown columns {unknown}; expected {REQUIRED_COLUMNS}, optional "
            f"{OPTIONAL_COLUMNS}, leader {leader} and follower {follower} (list columns to "
            "skip in dataset.ignore)"
        )
    if not len(table):
        raise ValueError(f"{path}: no rows after the header")
    numeric = {}
    for column in (*leader, *follower, "frame"):
        raw = table[column]
        empty = raw.isna() | (raw.astype(str).str.strip() == "")
        if empty.any():
            raise ValueError(f"{at(int(np.flatnonzero(empty)[0]))}: missing value in {column!r}")
        values = pd.to_numeric(raw, errors="coerce")
        bad = values.isna().to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{at(i)}: non-numeric value {raw.iloc[i]!r} in column {column!r}")
        values = values.to_numpy(dtype=float)
        if not np.isfinite(values).all():
            i = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(f"{at(i)}: non-finite value {raw.iloc[i]!r} in column {column!r}")
        numeric[column] = values
    frames = numeric["frame"]
    if not np.all(frames == np.round(frames)):
        i = int(np.flatnonzero(frames != np.round(frames))[0])
        raise ValueError(f"{at(i)}: frame {frames[i]:g} is not an integer")
    demo_ids = table["demo_id"].astype(str).str.strip().to_numpy()
    empty_ids = demo_ids == ""
    if empty_ids.any() or table["demo_id"].isna().any():
        i = int(np.flatnonzero(empty_ids | table["demo_id"].isna().to_numpy())[0])
        raise ValueError(f"{at(i)}: empty demo_id")
    keys = pd.DataFrame({"demo_id": demo_ids, "frame": frames})
    duplicate = keys.duplicated(keep="first").to_numpy()
    if duplicate.any():
        i = int(np.flatnonzero(duplicate)[0])
        first = int(np.flatnonzero((demo_ids == demo_ids[i]) & (frames == frames[i]))[0])
        raise ValueError(
            f"{at(i)}: duplicate row for demo_id {demo_ids[i]!r} frame {int(frames[i])} "
            f"(first at {unit} {int(lines[first])})"
        )
    has_split = "split" in columns
    leader_values = np.column_stack([numeric[c] for c in leader])
    follower_values = np.column_stack([numeric[c] for c in follower]) if follower else None
    demos = []
    for demo_id in dict.fromkeys(demo_ids):
        index = np.flatnonzero(demo_ids == demo_id)
        index = index[np.argsort(frames[index], kind="stable")]
        demo_frames = frames[index].astype(int)
        expected = np.arange(len(index))
        if not np.array_equal(demo_frames, expected):
            k = int(np.flatnonzero(demo_frames != expected)[0])
            raise ValueError(
                f"{at(int(index[k]))}: demo {demo_id!r} frames are not contiguous from 0: "
                f"found frame {demo_frames[k]} where {k} was expected"
            )
        interaction = _constant(table["interaction"], index, "interaction", demo_id, at)
        try:
            interaction = normalise_interaction(interaction)
        except (ValueError, TypeError) as error:
            raise ValueError(f"{at(int(index[0]))}: demo {demo_id!r}: {error}") from error
        split = _constant(table["split"], index, "split", demo_id, at) if has_split else None
        split = None if split in (None, "") else split
        if split not in (None, "train", "test"):
            raise ValueError(
                f"{at(int(index[0]))}: demo {demo_id!r} split {split!r}; expected train, test "
                f"or empty"
            )
        demos.append(
            Demonstration(
                leader=leader_values[index],
                follower=None if follower_values is None else follower_values[index],
                interaction=interaction,
                split=split,
                rate_hz=rate_hz,
                source_id=str(demo_id),
                leader_columns=tuple(_strip_role(c) for c in leader),
                follower_columns=tuple(_strip_role(c) for c in follower),
            )
        )
    check_min_length(demos, min_length, str(path))
    logger.info("read %d demonstrations (%d rows) from %s", len(demos), len(table), path)
    return Dataset(name, tuple(demos), rate_hz, {"path": str(path)})


def _constant(series: pd.Series, index: np.ndarray, column: str, demo_id: str, at) -> str | None:
    values = series.iloc[index].map(lambda v: None if v is None else str(v).strip()).to_numpy()
    first = values[0]
    differs = np.flatnonzero(values != first)
    if len(differs):
        k = int(differs[0])
        raise ValueError(
            f"{at(int(index[k]))}: demo {demo_id!r} has {column} {values[k]!r} but "
            f"{first!r} on its first frame; labels must be constant within a demo"
        )
    return first


def to_tidy_frame(dataset: Dataset) -> pd.DataFrame:
    """The tidy table of a dataset; leader and follower columns get a role prefix."""
    tables = []
    for demo in dataset:
        table = {
            "demo_id": demo.source_id,
            "interaction": demo.interaction,
            "split": demo.split or "",
            "frame": np.arange(demo.n_frames),
        }
        for j, column in enumerate(demo.leader_columns):
            table[f"leader_{column}"] = demo.leader[:, j]
        if demo.follower is not None:
            for j, column in enumerate(demo.follower_columns):
                table[f"follower_{column}"] = demo.follower[:, j]
        tables.append(pd.DataFrame(table))
    if not tables:
        raise ValueError(f"dataset {dataset.name!r} has no demonstrations to write")
    return pd.concat(tables, ignore_index=True)


def write_tidy(dataset: Dataset, path: str | Path, float_format: str = "%.6f") -> Path:
    """Write ``dataset`` as a tidy CSV, atomically (temporary file, then rename)."""
    text = to_tidy_frame(dataset).to_csv(index=False, float_format=float_format,
                                         lineterminator="\n")
    return atomic_write_text(Path(path), text)
