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
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import MISSING

from hsmm_study.config_rules import fraction, rule
from hsmm_study.data.core import (
    Dataset,
    Demonstration,
    check_min_length,
    decoding_error,
    normalise_interaction,
    read_text,
)
from hsmm_study.data.registry import DatasetEntry
from hsmm_study.results import atomic_write_text

if TYPE_CHECKING:  # pandas loads where a file is read or written, not with the schema
    import pandas as pd

logger = logging.getLogger(__name__)

REQUIRED_COLUMNS = ("demo_id", "interaction", "frame")
#: Rows per chunk of the fast CSV reader.
CHUNK_ROWS = 1 << 16
OPTIONAL_COLUMNS = ("split",)


def _read_csv_strict(path: Path, encoding: str | None = None) -> tuple[pd.DataFrame, np.ndarray]:
    import pandas as pd

    text = read_text(path, encoding, "dataset.encoding")  # Excel writes a BOM: allowed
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


def _csv_header(path: Path, encoding: str | None) -> list[str]:
    try:
        with path.open(newline="", encoding=encoding or "utf-8-sig") as handle:
            first = handle.readline()
    except UnicodeDecodeError as error:
        raise decoding_error(path, error, encoding, "dataset.encoding") from error
    except LookupError as error:
        raise ValueError(f"{path}: unknown dataset.encoding {encoding!r} ({error})") from error
    return next(csv.reader([first]), [])


def _read_csv_fast(path: Path, encoding: str | None, numeric: Sequence[str],
                   labels: Sequence[str]) -> tuple[pd.DataFrame, np.ndarray] | None:
    """The file through pandas' C parser (numeric columns as float64, labels as text),
    or None when anything is unusual (a parse error, a missing or non-finite value): the
    strict reader then finds the problem and names its line."""
    import pandas as pd

    raw = _csv_header(path, encoding)
    names = [name.strip() for name in raw]
    if not names or len(set(names)) != len(names) or not set(numeric) | set(labels) <= set(names):
        return None  # the strict reader names the problem (empty, duplicates, missing)
    dtype = {r: "float64" for r, n in zip(raw, names, strict=True) if n in numeric}
    dtype |= {r: str for r, n in zip(raw, names, strict=True) if n in labels}
    label_raw = [r for r, n in zip(raw, names, strict=True) if n in labels]
    categories: dict[str, dict[str, int]] = {r: {} for r in label_raw}
    chunks: dict[str, list[np.ndarray]] = {r: [] for r in raw}
    n_rows = 0
    try:
        reader = pd.read_csv(path, encoding=encoding or "utf-8-sig", dtype=dtype, header=0,
                             keep_default_na=False, skip_blank_lines=False, engine="c",
                             chunksize=CHUNK_ROWS)
        with reader:
            for chunk in reader:  # labels become codes chunk by chunk: no 2 M strings held
                if list(chunk.columns) != raw or chunk.isna().to_numpy().any():
                    return None  # a short row (missing fields are NaN) or an empty number
                for r in raw:
                    if r in categories:
                        codes, uniques = pd.factorize(chunk[r].to_numpy(object))
                        known = categories[r]
                        ids = np.array([known.setdefault(u, len(known)) for u in uniques],
                                       dtype=np.int64)
                        chunks[r].append(ids[codes])
                    else:  # a copy: a view would keep the chunk's whole 2-D block alive
                        chunks[r].append(chunk[r].to_numpy().copy())
                n_rows += len(chunk)
    except UnicodeDecodeError as error:
        raise decoding_error(path, error, encoding, "dataset.encoding") from error
    except (ValueError, pd.errors.ParserError):
        return None
    columns = {}
    for r, n in zip(raw, names, strict=True):
        parts = chunks.pop(r)
        values = (np.concatenate(parts) if parts
                  else np.empty(0, dtype=np.int64 if r in categories else float))
        if r in categories:
            values = pd.Categorical.from_codes(values, list(categories[r]))
        elif n in numeric and not np.isfinite(values).all():
            return None
        columns[n] = values
    frame = pd.DataFrame(columns, copy=False)
    with path.open("rb") as handle:
        handle.seek(0, 2)
        if handle.tell():
            handle.seek(-1, 2)
            if handle.read(1) != b"\n" and len(frame):
                logger.warning(
                    "%s line %d: the file ends without a newline; the row was read as "
                    "written, but if the file was cut off its last value may be incomplete",
                    path, len(frame) + 1)
    return frame, np.arange(2, len(frame) + 2)


def _read_parquet(path: Path) -> tuple[pd.DataFrame, np.ndarray]:
    import pandas as pd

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
    encoding: str | None = None,
) -> Dataset:
    """Read a tidy CSV or Parquet file into a :class:`Dataset` (see the module docstring).

    Every column must be required, optional, leader, follower or named in ``ignore``
    (e.g. the follower columns when classifying from the leader alone); any other column
    is an error, so a misspelt name never passes silently. ``encoding`` is the CSV's text
    encoding (None: UTF-8, with or without a byte-order mark); a file in another encoding is
    an error naming the file, the line and the option to pass.

    A well-formed CSV goes through pandas' C parser and one sort (2 M rows in seconds); any
    irregularity sends it through the strict line-by-line reader, which names the line.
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
    for role, columns in (("leader", leader), ("follower", follower)):
        reserved = [c for c in columns if c in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS)]
        if reserved:
            raise ValueError(f"tidy dataset: dataset.{role} names {reserved}, a column the "
                             f"format reserves ({', '.join(REQUIRED_COLUMNS + OPTIONAL_COLUMNS)}"
                             f"); list the numeric data columns only")
    parquet = path.suffix.lower() in (".parquet", ".pq")
    numeric_columns = list(dict.fromkeys([*leader, *follower, "frame"]))
    label_columns = ["demo_id", "interaction", "split"]
    fast = None if parquet else _read_csv_fast(path, encoding, numeric_columns, label_columns)
    if fast is None:
        fast = _read_parquet(path) if parquet else _read_csv_strict(path, encoding)
    table, lines = fast
    del fast  # ``table`` is the one reference to the parsed columns (freed below)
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
    numeric = {column: _numeric(table[column], column, at) for column in numeric_columns}
    n_rows = len(table)
    frames = numeric.pop("frame")
    if not np.all(frames == np.round(frames)):
        i = int(np.flatnonzero(frames != np.round(frames))[0])
        raise ValueError(f"{at(i)}: frame {frames[i]:g} is not an integer")
    codes, demo_names = _labels(table["demo_id"])
    empty = np.array([name in (None, "") for name in demo_names])
    if empty.any():
        i = int(np.flatnonzero(empty[codes])[0])
        raise ValueError(f"{at(i)}: empty demo_id")
    # one stable sort groups the rows by demo (in order of first appearance), then frame
    order = np.lexsort((frames, codes))
    sorted_codes, sorted_frames = codes[order], frames[order]
    same = (sorted_codes[1:] == sorted_codes[:-1]) & (sorted_frames[1:] == sorted_frames[:-1])
    if same.any():
        i = int(order[1:][same].min())  # the first row (in file order) repeating an earlier one
        first = int(np.flatnonzero((codes == codes[i]) & (frames == frames[i]))[0])
        raise ValueError(
            f"{at(i)}: duplicate row for demo_id {demo_names[codes[i]]!r} frame "
            f"{int(frames[i])} (first at {unit} {int(lines[first])})"
        )
    del same
    counts = np.bincount(codes, minlength=len(demo_names))
    starts = np.cumsum(counts) - counts
    position = np.arange(len(order)) - starts[sorted_codes]
    problems = []  # (demo, check, message): the first demo's first problem is reported
    bad = np.flatnonzero(sorted_frames != position)
    if bad.size:
        j = int(bad[0])
        problems.append((int(sorted_codes[j]), 0, (
            f"{at(int(order[j]))}: demo {demo_names[sorted_codes[j]]!r} frames are not "
            f"contiguous from 0: found frame {int(sorted_frames[j])} where {int(position[j])} "
            "was expected")))
    interaction_codes, interactions = _labels(table["interaction"])
    problems += _inconstant(interaction_codes[order], interactions, sorted_codes, starts,
                            order, demo_names, "interaction", 1, at)
    first_rows = order[starts]
    demo_interactions = interaction_codes[first_rows]
    canonical = {}
    for code in np.unique(demo_interactions):
        try:
            canonical[int(code)] = normalise_interaction(interactions[code])
        except (ValueError, TypeError) as error:
            demo = int(np.flatnonzero(demo_interactions == code)[0])
            problems.append((demo, 2, f"{at(int(first_rows[demo]))}: demo "
                                      f"{demo_names[demo]!r}: {error}"))
    has_split = "split" in columns
    if has_split:
        split_codes, splits = _labels(table["split"])
        problems += _inconstant(split_codes[order], splits, sorted_codes, starts, order,
                                demo_names, "split", 3, at)
        demo_splits = [None if splits[c] in (None, "") else splits[c]
                       for c in split_codes[first_rows]]
        wrong = [d for d, split in enumerate(demo_splits) if split not in (None, "train", "test")]
        if wrong:
            demo = wrong[0]
            problems.append((demo, 4, f"{at(int(first_rows[demo]))}: demo "
                                      f"{demo_names[demo]!r} split {demo_splits[demo]!r}; "
                                      "expected train, test or empty"))
    else:
        demo_splits = [None] * len(demo_names)
    del table  # the parsed columns live on in ``numeric`` only, freed as they are grouped
    if problems:
        raise ValueError(min(problems)[2])
    del position, sorted_frames, frames, codes, sorted_codes
    leader_values = _grouped(numeric, leader, order)
    follower_values = _grouped(numeric, follower, order) if follower else None
    leader_columns = tuple(_strip_role(c) for c in leader)
    follower_columns = tuple(_strip_role(c) for c in follower)
    demos = []
    for demo, (begin, count) in enumerate(zip(starts.tolist(), counts.tolist(), strict=True)):
        rows = slice(begin, begin + count)
        demos.append(
            Demonstration(
                leader=leader_values[rows],
                follower=None if follower_values is None else follower_values[rows],
                interaction=canonical[int(demo_interactions[demo])],
                split=demo_splits[demo],
                rate_hz=rate_hz,
                source_id=str(demo_names[demo]),
                leader_columns=leader_columns,
                follower_columns=follower_columns,
            )
        )
    check_min_length(demos, min_length, str(path))
    logger.info("read %d demonstrations (%d rows) from %s", len(demos), n_rows, path)
    return Dataset(name, tuple(demos), rate_hz, {"path": str(path)})


def _grouped(numeric: dict[str, np.ndarray], columns: Sequence[str],
             order: np.ndarray) -> np.ndarray:
    """The ``columns`` (removed from ``numeric`` one by one, so each parsed column is freed
    as soon as it is copied) as one (rows, columns) array in ``order``."""
    out = np.empty((len(order), len(columns)))
    for j, column in enumerate(columns):
        out[:, j] = numeric.pop(column)[order]
    return out


def _numeric(raw: pd.Series, column: str, at) -> np.ndarray:
    """``raw`` as float64; the first missing, non-numeric or non-finite value is an error."""
    import pandas as pd

    if pd.api.types.is_float_dtype(raw.dtype):  # the fast reader's already checked column
        return raw.to_numpy(dtype=float)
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
    return values


def _labels(series: pd.Series) -> tuple[np.ndarray, list[str | None]]:
    """Codes of the stripped text values of ``series`` in order of first appearance, and
    the values (None for a missing one)."""
    import pandas as pd

    if isinstance(series.dtype, pd.CategoricalDtype):
        categories = pd.Series(series.cat.categories).astype(str).str.strip()
        category_codes, stripped = pd.factorize(categories)
        raw = series.cat.codes.to_numpy()
        mapped = np.where(raw >= 0, category_codes[np.maximum(raw, 0)], -1)
        codes, firsts = pd.factorize(mapped)
        return codes, [None if m < 0 else str(stripped[m]) for m in firsts]
    values = series.astype(object)
    missing = values.isna()
    text = values.astype(str).str.strip().where(~missing, "\x00missing")
    codes, uniques = pd.factorize(text)
    return codes, [None if u == "\x00missing" else str(u) for u in uniques]


def _inconstant(sorted_values: np.ndarray, values: list, sorted_codes: np.ndarray,
                starts: np.ndarray, order: np.ndarray, demo_names: list, column: str,
                check: int, at) -> list[tuple[int, int, str]]:
    """The first row whose ``column`` differs from its demo's first frame, as a problem."""
    first = sorted_values[starts][sorted_codes]
    bad = np.flatnonzero(sorted_values != first)
    if not bad.size:
        return []
    j = int(bad[0])
    demo = int(sorted_codes[j])
    return [(demo, check, (
        f"{at(int(order[j]))}: demo {demo_names[demo]!r} has {column} "
        f"{values[sorted_values[j]]!r} but {values[first[j]]!r} on its first frame; labels "
        "must be constant within a demo"))]


def to_tidy_frame(dataset: Dataset) -> pd.DataFrame:
    """The tidy table of a dataset; leader and follower columns get a role prefix."""
    import pandas as pd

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


# --------------------------------------------------------------------------- the dataset
@dataclass
class TidyDatasetConfig:
    """A tidy CSV/Parquet file (``docs/data.md``); ``follower: []`` for leader-only data.

    Demonstrations without a ``split`` get the per-interaction first-``train_fraction``
    split unless ``split_unlabelled`` is false.
    """

    name: str = "tidy"
    path: str = MISSING
    leader: list[str] = MISSING
    follower: list[str] = field(default_factory=list)
    # Columns of the file to skip (e.g. the follower's, for leader-only classification).
    ignore: list[str] = field(default_factory=list)
    rate_hz: float = rule(MISSING, above=0)
    split_unlabelled: bool = True
    train_fraction: float = fraction(0.8)
    min_length: int = rule(2, at_least=1)
    # Text encoding of a CSV; null: UTF-8 (a byte-order mark allowed), e.g. latin-1, utf-16.
    encoding: str | None = None
    # Unit of the follower's columns (m for positions, rad for joint angles).
    units: str = "m"


def _file(cfg: TidyDatasetConfig) -> list[Path]:
    return [Path(cfg.path)]


def _load(cfg: TidyDatasetConfig) -> Dataset:
    from hsmm_study.data.loading import split_unlabelled  # features (numba): when used

    dataset = read_tidy(cfg.path, cfg.leader, cfg.follower, cfg.rate_hz,
                        min_length=cfg.min_length, ignore=cfg.ignore, encoding=cfg.encoding)
    return split_unlabelled(dataset, cfg.train_fraction) if cfg.split_unlabelled else dataset


DATASETS = (DatasetEntry("tidy", TidyDatasetConfig, _load, _file, "user-supplied tidy CSV"),)
