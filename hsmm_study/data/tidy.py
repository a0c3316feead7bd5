"""The tidy format for anybody's own recordings: one row per frame.

Required columns ``demo_id, interaction, frame``; optional ``split`` (train, test or
empty); then numeric columns, of which the dataset config names the leader's and the
follower's (no follower columns: leader-only data). Within a demonstration the frames are
the integers 0..T-1 (any row order), the interaction and split are constant. A ``leader_``
or ``follower_`` prefix is removed from the column names the demonstrations carry (so
``leader_right_wrist_x`` becomes ``right_wrist_x``). Every violation is a one-line
ValueError naming the file and its line (CSV, the header being line 1) or row (Parquet)
and the column: unknown or missing columns (a semicolon file gets a hint to ``dataset.sep``
and ``dataset.decimal``), a row whose field count differs from the header's, ignored
columns included (e.g. a truncated last line), missing, non-numeric, non-finite or absurd
(|x| > ``ABSURD``) values, duplicate (demo_id, frame) rows, non-contiguous frames,
conflicting labels, unknown interaction names. Nothing is repaired or dropped. A file that
ends without a newline gets a warning naming its last line: a cut inside the last number
keeps the field count, so the row is read as written. Only a regular file is opened.
"""

from __future__ import annotations

import codecs
import csv
import io
import itertools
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
    normalise_interaction,
    open_regular,
    regular_file,
    unicode_error,
)
from hsmm_study.data.registry import DatasetEntry, DatasetSchema
from hsmm_study.results import atomic_write_text

if TYPE_CHECKING:  # pandas loads where a file is read or written, not with the schema
    import pandas as pd

logger = logging.getLogger(__name__)

REQUIRED_COLUMNS = ("demo_id", "interaction", "frame")
#: Rows per chunk of the fast CSV reader.
CHUNK_ROWS = 1 << 16
OPTIONAL_COLUMNS = ("split",)
#: Bytes per read of the separator count. Small: freeing a larger block raises glibc's
#: mmap threshold, and the parsed columns then come from the heap and are not returned when
#: freed (16 MiB blocks cost 150 MiB more peak memory on 2 M rows).
COUNT_BLOCK = 1 << 20
#: Largest magnitude a numeric cell may have: beyond it a value is a unit or export error.
ABSURD = 1e12
#: Separators suggested when the header holds one of them and not the configured one.
_OTHER_SEPARATORS = (";", "\t", "|")
_NO_NEWLINE = ("%s line %d: the file ends without a newline; the row was read as written, but "
               "if the file was cut off its last value may be incomplete")


@dataclass(frozen=True)
class _Csv:
    """How to read one CSV: its path, text encoding, separator and decimal mark."""

    path: Path
    encoding: str | None
    sep: str
    decimal: str

    def text(self) -> io.TextIOWrapper:
        """The file as text (csv-module newlines), opened only if it is a regular file."""
        handle = open_regular(self.path, "tidy file")
        return io.TextIOWrapper(handle, encoding=self.encoding or "utf-8-sig", newline="")

    def decode_error(self, error: UnicodeError) -> ValueError:
        return unicode_error(self.path, error, self.encoding, "dataset.encoding")

    def separator_hint(self, header: Sequence[str]) -> str:
        """A hint to ``dataset.sep``/``dataset.decimal`` when the one-column header holds
        another separator (a semicolon file exported with decimal commas), else ''."""
        if len(header) != 1:
            return ""
        found = next((other for other in _OTHER_SEPARATORS if other in header[0]), None)
        if found is None:
            return ""
        return (f"; the header is one column holding {found!r}: the file seems separated by "
                f"{found!r}; pass \"dataset.sep={found!r}\" (and \"dataset.decimal=','\" if its "
                "numbers have decimal commas)")


def _header(csv_file: _Csv) -> list[str]:
    """The column names of the first line as written (unstripped, as pandas sees them);
    an empty file or a repeated name is an error."""
    try:
        with csv_file.text() as text:
            first = text.readline()
    except UnicodeError as error:
        raise csv_file.decode_error(error) from error
    except LookupError as error:
        raise ValueError(f"{csv_file.path}: unknown dataset.encoding {csv_file.encoding!r} "
                         f"({error})") from error
    raw = next(csv.reader([first], delimiter=csv_file.sep), [])
    if not raw:
        raise ValueError(f"{csv_file.path}: empty file; expected a header with "
                         f"{REQUIRED_COLUMNS}")
    names = [name.strip() for name in raw]
    duplicated = {name for name in names if names.count(name) > 1}
    if duplicated:
        raise ValueError(f"{csv_file.path} line 1: duplicate column names {sorted(duplicated)}")
    return raw


def _value_problem(text: str, decimal: str, column: str) -> str | None:
    """What is wrong with one cell of the numeric ``column`` as written (None: nothing)."""
    text = text.strip()
    if not text:
        return f"missing value in column {column!r}"
    try:
        value = float(text.replace(decimal, ".") if decimal != "." else text)
    except ValueError:
        return f"non-numeric value {text!r} in column {column!r}"
    if not np.isfinite(value):
        return f"non-finite value {text!r} in column {column!r}"
    if abs(value) > ABSURD:
        return (f"absurd value {text!r} in column {column!r} (its magnitude is above "
                f"{ABSURD:.0e}: check the units and the export)")
    return None


def _scan(csv_file: _Csv, header: Sequence[str], numeric: Sequence[str],
          first_row: int | None, one_row_per_line: bool) -> np.ndarray | None:
    """The bad-line search: raise the first row-level problem of the file (a wrong field
    count anywhere; a missing, non-numeric, non-finite or absurd value in ``numeric`` in
    the data rows from ``first_row`` on, None: none checked), naming its line and column.

    With ``one_row_per_line`` (no quotes, every line has the header's field count) the rows
    before ``first_row`` are skipped unparsed. Returns the line number of each data row
    when every row is well-formed and that was not known, else None."""
    checked = [(j, name) for j, name in enumerate(header) if name in numeric]
    path, n_fields = csv_file.path, len(header)
    skip = first_row if one_row_per_line and first_row is not None else 0
    lines = None if one_row_per_line else []
    try:
        with csv_file.text() as text:
            for _ in itertools.islice(text, skip + 1):
                pass  # the header and the rows the fast reader has checked
            reader = csv.reader(text, delimiter=csv_file.sep)
            row_index, line = skip, skip + 1
            for row in reader:
                line = skip + 1 + reader.line_num
                if not row:
                    raise ValueError(f"{path} line {line}: empty line")
                if len(row) != n_fields:
                    cut = _ends_without_newline(path) and next(reader, None) is None
                    hint = (" (truncated last line: the file ends without a newline)"
                            if cut else "")
                    raise ValueError(f"{path} line {line}: {len(row)} fields; the header has "
                                     f"{n_fields}{hint}")
                if first_row is not None and row_index >= first_row:
                    for j, name in checked:
                        problem = _value_problem(row[j], csv_file.decimal, name)
                        if problem is not None:
                            raise ValueError(f"{path} line {line}: {problem}")
                if lines is not None:
                    lines.append(line)
                row_index += 1
    except UnicodeError as error:
        raise csv_file.decode_error(error) from error
    return None if lines is None else np.array(lines)


def _ends_without_newline(path: Path) -> bool:
    with open_regular(path, "tidy file") as handle:
        size = handle.seek(0, 2)
        if not size:
            return False
        handle.seek(-1, 2)
        return handle.read(1) not in (b"\n", b"\r")


def _one_row_per_line(csv_file: _Csv, n_fields: int) -> bool:
    """Whether each line of the file is one row with ``n_fields`` fields, as far as counting
    its bytes tells (at memchr speed): no quote character, and exactly ``n_fields - 1``
    separators per line in total (the C parser refuses a row with too many, so then none
    has too few). False for an encoding in which those bytes may stand for other
    characters (e.g. UTF-16)."""
    name = codecs.lookup(csv_file.encoding or "utf-8").name
    if not (csv_file.sep.isascii()
            and name.startswith(("utf-8", "ascii", "iso8859", "latin", "cp125", "mac-"))):
        return False
    separator, separators, newlines, last = csv_file.sep.encode("ascii"), 0, 0, b"\n"
    with open_regular(csv_file.path, "tidy file") as handle:
        while block := handle.read(COUNT_BLOCK):
            if b'"' in block:
                return False
            separators += block.count(separator)
            newlines += block.count(b"\n")
            last = block[-1:]
    return separators == (n_fields - 1) * (newlines + (last != b"\n"))


def _read_csv_strict(csv_file: _Csv, header: Sequence[str],
                     numeric: Sequence[str]) -> tuple[pd.DataFrame, np.ndarray]:
    """Every row as text, each checked (:func:`_scan`); the reader of last resort."""
    import pandas as pd

    _scan(csv_file, header, numeric, first_row=0, one_row_per_line=False)
    try:
        with csv_file.text() as text:
            reader = csv.reader(text, delimiter=csv_file.sep)
            next(reader)
            body, lines = [], []
            for row in reader:
                body.append(row)
                lines.append(reader.line_num)
    except UnicodeError as error:
        raise csv_file.decode_error(error) from error
    if body and _ends_without_newline(csv_file.path):
        logger.warning(_NO_NEWLINE, csv_file.path, lines[-1])
    table = pd.DataFrame(body, columns=list(header), dtype=object)
    if csv_file.decimal != ".":
        for column in numeric:
            table[column] = table[column].str.replace(csv_file.decimal, ".", regex=False)
    return table, np.array(lines)


def _read_csv_fast(csv_file: _Csv, raw: Sequence[str], numeric: Sequence[str],
                   labels: Sequence[str]) -> tuple[pd.DataFrame, np.ndarray] | None:
    """The file through pandas' C parser (numeric columns as float64, every other column
    as text), with its field counts checked from the count of separators. A row that is
    unusual (a short or long row, a missing, non-finite or absurd value, a parse error)
    starts the bad-line search (:func:`_scan`) from that row's chunk, which names the line;
    None when the search finds nothing (the strict reader then decides)."""
    import pandas as pd

    raw, header = list(raw), [name.strip() for name in raw]
    aligned = _one_row_per_line(csv_file, len(header))
    dtype = {r: ("float64" if n in numeric else str) for r, n in zip(raw, header, strict=True)}
    categories: dict[str, dict[str, int]] = {
        r: {} for r, n in zip(raw, header, strict=True) if n in labels}
    chunks: dict[str, list[np.ndarray]] = {r: [] for r in raw}
    floats = {r for r, n in zip(raw, header, strict=True) if n in numeric}
    n_rows, suspect = 0, None
    try:
        with open_regular(csv_file.path, "tidy file") as handle, pd.read_csv(
                handle, encoding=csv_file.encoding or "utf-8-sig", sep=csv_file.sep,
                decimal=csv_file.decimal, dtype=dtype, header=0, keep_default_na=False,
                skip_blank_lines=False, engine="c", chunksize=CHUNK_ROWS) as reader:
            for chunk in reader:  # labels become codes chunk by chunk: no 2 M strings held
                if list(chunk.columns) != raw:
                    suspect = n_rows
                    break
                for r in raw:
                    if r in categories:
                        codes, uniques = pd.factorize(chunk[r].to_numpy(object))
                        known = categories[r]
                        ids = np.array([known.setdefault(u, len(known)) for u in uniques],
                                       dtype=np.int64)
                        chunks[r].append(ids[codes])
                    elif r in floats:  # a copy: a view would keep the chunk's block alive
                        values = chunk[r].to_numpy().copy()
                        bad = _first_bad(values)
                        if bad is not None:
                            row = n_rows + bad
                            suspect = row if suspect is None else min(suspect, row)
                        chunks[r].append(values)
                if suspect is not None:
                    break
                n_rows += len(chunk)
    except UnicodeError as error:
        raise csv_file.decode_error(error) from error
    except pd.errors.ParserError:  # e.g. a row with too many fields: the counts find it
        chunks.clear()
        _scan(csv_file, header, numeric, None, one_row_per_line=False)
        return None
    except ValueError:  # a value the C parser cannot convert, in the chunk from n_rows
        suspect = n_rows
    if suspect is not None:
        chunks.clear()  # the columns read so far are not needed to name the bad line
        _scan(csv_file, header, numeric, suspect, one_row_per_line=aligned)
        return None
    lines = None if aligned else _scan(csv_file, header, numeric, None, one_row_per_line=False)
    columns = {}
    for r, n in zip(raw, header, strict=True):
        parts = chunks.pop(r)
        if r in categories:
            codes = np.concatenate(parts) if parts else np.empty(0, dtype=np.int64)
            columns[n] = pd.Categorical.from_codes(codes, list(categories[r]))
        elif n in numeric:
            columns[n] = np.concatenate(parts) if parts else np.empty(0)
    frame = pd.DataFrame(columns, copy=False)
    if len(frame) and _ends_without_newline(csv_file.path):
        logger.warning(_NO_NEWLINE, csv_file.path, len(frame) + 1 if lines is None
                       else int(lines[-1]))
    return frame, np.arange(2, len(frame) + 2) if lines is None else lines


def _first_bad(values: np.ndarray) -> int | None:
    """The index of the first missing (NaN), non-finite or absurd value, or None."""
    ok = np.abs(values) <= ABSURD  # NaN fails the comparison too
    return None if ok.all() else int(np.argmin(ok))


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
    sep: str = ",",
    decimal: str = ".",
) -> Dataset:
    """Read a tidy CSV or Parquet file into a :class:`Dataset` (see the module docstring).

    Every column must be required, optional, leader, follower or named in ``ignore``
    (e.g. the follower columns when classifying from the leader alone, or ``split`` to
    disregard the file's split); any other column is an error, so a misspelt name never
    passes silently. ``encoding`` is the CSV's text encoding (None: UTF-8, with or without
    a byte-order mark), ``sep`` its field separator and ``decimal`` its decimal mark; a file
    in another encoding is an error naming the file, the line and the option to pass.

    A well-formed CSV goes through pandas' C parser and one sort (2 M rows in seconds); an
    irregular row starts the bad-line search from its chunk, which names the line.
    """
    path = Path(path)
    try:
        regular_file(path, "tidy file")
    except ValueError as error:
        raise ValueError(f"{error}; expected a CSV or Parquet file with columns "
                         f"{REQUIRED_COLUMNS} + numeric columns") from error
    leader, follower, ignore = list(leader), list(follower), list(ignore)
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
    _check_format(sep, decimal)
    parquet = path.suffix.lower() in (".parquet", ".pq")
    numeric_columns = list(dict.fromkeys([*leader, *follower, "frame"]))
    label_columns = ["demo_id", "interaction"] + ([] if "split" in ignore else ["split"])
    if parquet:
        table, lines = _read_parquet(path)
        _check_columns(path, list(table.columns), leader, follower, ignore)
    else:
        csv_file = _Csv(path, encoding, sep, decimal)
        raw = _header(csv_file)
        header = [name.strip() for name in raw]
        _check_columns(path, header, leader, follower, ignore, csv_file.separator_hint(header))
        fast = _read_csv_fast(csv_file, raw, numeric_columns, label_columns)
        if fast is None:
            fast = _read_csv_strict(csv_file, header, numeric_columns)
        table, lines = fast
        del fast  # ``table`` is the one reference to the parsed columns (freed below)
    unit = "row" if parquet else "line"

    def at(index: int) -> str:
        return f"{path} {unit} {int(lines[index])}"

    columns = list(table.columns)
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
    has_split = "split" in columns and "split" not in ignore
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


def _check_format(sep: str, decimal: str) -> None:
    """``dataset.sep`` and ``dataset.decimal`` are one character each, and differ."""
    for key, value in (("dataset.sep", sep), ("dataset.decimal", decimal)):
        if not isinstance(value, str) or len(value) != 1 or value in "\"\r\n":
            raise ValueError(f"{key} must be one character other than a quote or newline, "
                             f"found {value!r}")
    if sep == decimal:
        raise ValueError(f"dataset.sep and dataset.decimal are both {sep!r}; they must differ")


def _check_columns(path: Path, columns: Sequence[str], leader: Sequence[str],
                   follower: Sequence[str], ignore: Sequence[str], hint: str = "") -> None:
    """Every column of the file has a role and every configured column is in the file."""
    columns = list(columns)
    missing = [c for c in (*REQUIRED_COLUMNS, *leader, *follower) if c not in columns]
    if missing:
        raise ValueError(f"{path}: missing required columns {missing}; found {columns}{hint}")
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


def _grouped(numeric: dict[str, np.ndarray], columns: Sequence[str],
             order: np.ndarray) -> np.ndarray:
    """The ``columns`` (removed from ``numeric`` one by one, so each parsed column is freed
    as soon as it is copied) as one (rows, columns) array in ``order``."""
    out = np.empty((len(order), len(columns)))
    for j, column in enumerate(columns):
        out[:, j] = numeric.pop(column)[order]
    return out


def _numeric(raw: pd.Series, column: str, at) -> np.ndarray:
    """``raw`` as float64; the first missing, non-numeric, non-finite or absurd (|x| >
    ``ABSURD``) value is an error naming its line (``at``) and column."""
    import pandas as pd

    if pd.api.types.is_float_dtype(raw.dtype):  # the fast reader's already checked column
        return raw.to_numpy(dtype=float)
    empty = raw.isna() | (raw.astype(str).str.strip() == "")
    if empty.any():
        i = int(np.flatnonzero(empty)[0])
        raise ValueError(f"{at(i)}: missing value in column {column!r}")
    values = pd.to_numeric(raw, errors="coerce")
    bad = values.isna().to_numpy()
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{at(i)}: non-numeric value {raw.iloc[i]!r} in column {column!r}")
    values = values.to_numpy(dtype=float)
    bad = ~(np.abs(values) <= ABSURD)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{at(i)}: {_value_problem(str(raw.iloc[i]), '.', column)}")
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
class TidyDatasetConfig(DatasetSchema):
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
    # Text encoding of a CSV; null: UTF-8 (a byte-order mark allowed), e.g. latin-1, utf-16.
    encoding: str | None = None
    # Field separator and decimal mark of a CSV (e.g. ";" and "," from a German Excel).
    sep: str = ","
    decimal: str = "."
    # Unit of the follower's columns (m for positions, rad for joint angles).
    units: str = "m"


def _file(cfg: TidyDatasetConfig) -> list[Path]:
    return [Path(cfg.path)]


def _load(cfg: TidyDatasetConfig) -> Dataset:
    from hsmm_study.data.loading import split_unlabelled  # features (numba): when used

    dataset = read_tidy(cfg.path, cfg.leader, cfg.follower, cfg.rate_hz,
                        min_length=cfg.min_length, ignore=cfg.ignore, encoding=cfg.encoding,
                        sep=cfg.sep, decimal=cfg.decimal)
    return split_unlabelled(dataset, cfg.train_fraction) if cfg.split_unlabelled else dataset


DATASETS = (DatasetEntry("tidy", TidyDatasetConfig, _load, _file, "user-supplied tidy CSV"),)
