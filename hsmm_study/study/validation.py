"""Read the questionnaire CSVs and validate them, collecting every problem at once.

Every problem names the file, the line (the header is line 1) and the offending value;
``load_study`` raises one ``ValueError`` listing all of them. Nothing is averaged, filled in
or dropped silently: participants marked ``included=no`` in ``participants.csv`` are the
only rows removed, and they are reported in ``StudyData.excluded`` and in the log.
"""

from __future__ import annotations

import itertools
import logging
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from hsmm_study.data.core import decoding_error
from hsmm_study.results import ProblemList
from hsmm_study.study.schema import (
    PARTICIPANTS_COLUMNS,
    RATINGS_COLUMNS,
    REPEAT_COLUMNS,
    YES_NO,
    StudyData,
)
from hsmm_study.study.statistics import MIN_PARTICIPANTS

logger = logging.getLogger(__name__)

_INTEGER = re.compile(r"^[+-]?\d+(\.0*)?$")
_MAX_LINES_SHOWN = 8
#: Key columns that identify one rating / one yes-no answer.
RATING_KEY = ("participant", "condition", "trial", "item")
REPEAT_KEY = ("participant", "condition", "trial")


class _Problems:
    """Collects problems as ``file line N: message`` strings."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def add(self, source: str, message: str, line: int | None = None) -> None:
        where = f"{source} line {line}" if line is not None else source
        self.messages.append(f"{where}: {message}")

    def raise_if_any(self) -> None:
        if self.messages:
            raise ProblemList(f"{len(self.messages)} problem(s) in the study files",
                              self.messages)


#: Demographic answers read as missing (case-insensitive), besides an empty field.
MISSING_TOKENS = ("", "NA", "n/a", "nan", "-")


def _lines_text(lines: Sequence[int]) -> str:
    shown = ", ".join(str(n) for n in lines[:_MAX_LINES_SHOWN])
    more = len(lines) - _MAX_LINES_SHOWN
    return shown + (f" and {more} more" if more > 0 else "")


def _read_csv(path: str | Path, problems: _Problems) -> pd.DataFrame | None:
    path = Path(path)
    if not path.is_file():
        where = "" if path.is_absolute() else f" (relative to the working directory {Path.cwd()})"
        problems.add(str(path), f"file not found{where}")
        return None
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except UnicodeDecodeError as error:
        message = str(decoding_error(path, error, None, None))
        problems.add(str(path), message.removeprefix(f"{path} ").removeprefix(f"{path}: "))
        return None
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        problems.add(str(path), f"cannot be read as CSV ({error})")
        return None
    return _clean_strings(frame)


def _clean_strings(frame: pd.DataFrame) -> pd.DataFrame:
    frame = frame.copy()
    frame.columns = [str(c).strip() for c in frame.columns]
    for column in frame.columns:
        frame[column] = frame[column].map(lambda v: "" if pd.isna(v) else str(v).strip())
    return frame.reset_index(drop=True)


def _line(index: int) -> int:
    return int(index) + 2


def _check_columns(frame: pd.DataFrame, required: Iterable[str], source: str,
                   problems: _Problems) -> bool:
    missing = [c for c in required if c not in frame.columns]
    if missing:
        problems.add(source, f"missing column(s) {missing}; found columns {list(frame.columns)}",
                     line=1)
        return False
    return True


def _parse_int(value: str) -> int | None:
    return int(float(value)) if _INTEGER.match(value) else None


def _check_nonempty(frame: pd.DataFrame, columns: Iterable[str], source: str,
                    problems: _Problems) -> None:
    for column in columns:
        for index in frame.index[frame[column] == ""]:
            problems.add(source, f"empty '{column}'", line=_line(index))


def _check_labels(frame: pd.DataFrame, column: str, allowed: Sequence[str] | None,
                  source: str, problems: _Problems) -> None:
    if allowed is None:
        return
    present = frame[column][frame[column] != ""]
    for value, rows in present[~present.isin(list(allowed))].groupby(present).groups.items():
        problems.add(source, f"unknown {column} '{value}' (expected one of {list(allowed)}) "
                             f"on line(s) {_lines_text([_line(i) for i in rows])}")


def _check_duplicates(frame: pd.DataFrame, key: Sequence[str], source: str,
                      problems: _Problems) -> None:
    duplicated = frame[frame.duplicated(list(key), keep=False)]
    groups = duplicated.groupby(list(key) if len(key) > 1 else key[0], sort=True).groups
    for values, rows in groups.items():
        values = values if len(key) > 1 else (values,)
        described = ", ".join(f"{k}={v!r}" for k, v in zip(key, values, strict=True))
        problems.add(source, f"duplicate rows for {described} on lines "
                             f"{_lines_text([_line(i) for i in rows])}")


def _parse_trials(frame: pd.DataFrame, source: str, problems: _Problems) -> pd.Series:
    parsed = frame["trial"].map(_parse_int)
    for index, raw, value in zip(frame.index, frame["trial"], parsed, strict=True):
        if raw != "" and (pd.isna(value) or value < 1):
            problems.add(source, f"trial '{raw}' is not a positive integer", line=_line(index))
    return parsed


def _check_trials(frame: pd.DataFrame, parsed: pd.Series, allowed: Sequence[int], source: str,
                  problems: _Problems) -> None:
    bad = parsed.notna() & ~parsed.isin(list(allowed))
    for index in frame.index[bad]:
        problems.add(source, f"unknown trial '{frame.at[index, 'trial']}' (expected one of "
                             f"{list(allowed)})", line=_line(index))


def _parse_yes_no(frame: pd.DataFrame, column: str, source: str,
                  problems: _Problems) -> pd.Series:
    parsed = frame[column].str.lower().map(YES_NO)
    for index in frame.index[parsed.isna()]:
        problems.add(source, f"{column} '{frame.at[index, column]}' is not yes/no",
                     line=_line(index))
    return parsed


def _check_grid(frame: pd.DataFrame, participants: Sequence[str], dims: dict[str, Sequence],
                source: str, what: str, problems: _Problems) -> None:
    """Every participant must have one row for every combination of ``dims``. The rows are
    looked up in one set first: only a participant with a gap is compared in pandas (the
    message's cells and their order)."""
    expected = pd.MultiIndex.from_product([list(v) for v in dims.values()], names=list(dims))
    present_rows = set(zip(frame["participant"], *(frame[k] for k in dims), strict=True))
    cells = list(itertools.product(*(list(v) for v in dims.values())))
    for participant in participants:
        if all((participant, *cell) in present_rows for cell in cells):
            continue
        rows = frame[frame["participant"] == participant]
        present = pd.MultiIndex.from_frame(rows[list(dims)]) if len(rows) else expected[:0]
        missing = expected.difference(present)
        if len(missing):
            cells = [", ".join(f"{k}={v!r}" for k, v in zip(dims, cell, strict=True))
                     for cell in missing[:_MAX_LINES_SHOWN]]
            more = len(missing) - len(cells)
            problems.add(source, f"participant '{participant}' has no {what} for "
                                 f"{'; '.join(cells)}" + (f" and {more} more" if more > 0 else ""))


def _first_lines(frame: pd.DataFrame, participants: Iterable[str]) -> dict[str, int]:
    firsts = frame.index.to_series().groupby(frame["participant"]).min()
    return {p: _line(firsts[p]) for p in participants}


def _sort_design(frame: pd.DataFrame, conditions: Sequence[str], items: Sequence[str],
                 key: Sequence[str]) -> pd.DataFrame:
    """Sort by ``key`` with conditions and items in design order."""
    order = {"condition": {c: k for k, c in enumerate(conditions)},
             "item": {i: k for k, i in enumerate(items)}}
    return frame.sort_values(list(key), key=lambda col: col.map(order[col.name])
                             if col.name in order else col).reset_index(drop=True)


def validate_study(
    ratings: pd.DataFrame,
    repeat: pd.DataFrame | None = None,
    participants: pd.DataFrame | None = None,
    *,
    scale_min: int = 1,
    scale_max: int = 7,
    conditions: Sequence[str] | None = None,
    items: Sequence[str] | None = None,
    trials: Sequence[int] | None = None,
    sources: tuple[str, str, str] = ("ratings.csv", "repeat.csv", "participants.csv"),
) -> StudyData:
    """Validate the three tables (cells as strings, row i is file line i + 2).

    ``conditions``, ``items`` and ``trials`` fix the expected design; when None they are the
    values found among the included participants (conditions and items in order of first
    appearance, trials sorted). Raises one ``ValueError`` listing every
    problem.
    """
    if not isinstance(scale_min, int) or not isinstance(scale_max, int) or scale_min >= scale_max:
        raise ValueError(f"scale_min and scale_max must be integers with scale_min < scale_max; "
                         f"found scale_min={scale_min!r}, scale_max={scale_max!r}")
    problems = _Problems()
    ratings = _clean_strings(ratings)
    repeat = None if repeat is None else _clean_strings(repeat)
    participants = None if participants is None else _clean_strings(participants)
    src_ratings, src_repeat, src_participants = sources

    ratings_ok = _check_columns(ratings, RATINGS_COLUMNS, src_ratings, problems)
    repeat_ok = repeat is None or _check_columns(repeat, REPEAT_COLUMNS, src_repeat, problems)
    participants_ok = participants is None or _check_columns(
        participants, PARTICIPANTS_COLUMNS, src_participants, problems)
    if not (ratings_ok and repeat_ok and participants_ok):
        problems.raise_if_any()
    extra = [c for c in ratings.columns if c not in RATINGS_COLUMNS]
    if extra:
        logger.warning("%s: ignoring extra column(s) %s", src_ratings, extra)

    # participants.csv: ids, inclusion flag, demographic columns
    excluded: set[str] = set()
    demographics = None
    if participants is not None:
        _check_nonempty(participants, ["participant"], src_participants, problems)
        _check_duplicates(participants, ["participant"], src_participants, problems)
        included = _parse_yes_no(participants, "included", src_participants, problems)
        excluded = set(participants.loc[included == False, "participant"])  # noqa: E712
        demographics = participants[included == True].drop(columns="included")  # noqa: E712
        tokens = [t.lower() for t in MISSING_TOKENS]
        for column in demographics.columns.drop("participant"):
            values = demographics[column]
            demographics[column] = values.mask(values.str.lower().isin(tokens), pd.NA)
            answered = demographics[column].dropna()
            numeric = pd.to_numeric(answered, errors="coerce")
            if numeric.notna().all():
                demographics[column] = pd.to_numeric(demographics[column]).astype(float)
            elif numeric.notna().any():  # numbers and text: a typo, not a category
                for index, value in answered[numeric.isna()].items():
                    problems.add(src_participants, f"column {column!r} holds numbers, but "
                                 f"{value!r} is not a number (leave it empty or write one of "
                                 f"the missing-value tokens {list(MISSING_TOKENS[1:])})",
                                 line=_line(index))
        demographics = demographics.reset_index(drop=True)

    rating_ids = set(ratings["participant"]) - {""}
    if participants is not None:
        listed = set(participants["participant"]) - {""}
        first = _first_lines(ratings[ratings["participant"].isin(rating_ids - listed)],
                             rating_ids - listed)
        for pid in sorted(rating_ids - listed):
            problems.add(src_ratings, f"participant '{pid}' is not in {src_participants}",
                         line=first[pid])
        for index, pid in participants["participant"].items():
            if pid and pid not in rating_ids and pid not in excluded:
                problems.add(src_participants, f"included participant '{pid}' has no ratings "
                                               f"in {src_ratings}", line=_line(index))
    if repeat is not None:
        repeat_ids = set(repeat["participant"]) - {""}
        first = _first_lines(repeat, repeat_ids - rating_ids)
        for pid in sorted(repeat_ids - rating_ids - excluded):
            problems.add(src_repeat, f"participant '{pid}' has no ratings in {src_ratings}",
                         line=first[pid])
        for pid in sorted(rating_ids - repeat_ids - excluded):
            problems.add(src_repeat, f"participant '{pid}' of {src_ratings} has no answers")

    if excluded:
        logger.info("excluding %d participant(s) marked included=no: %s", len(excluded),
                    sorted(excluded))
    ratings = ratings[~ratings["participant"].isin(excluded)]
    if repeat is not None:
        repeat = repeat[~repeat["participant"].isin(excluded)]

    # ratings.csv row by row
    _check_nonempty(ratings, ["participant", "interaction", "condition", "item", "trial",
                              "rating"], src_ratings, problems)
    trial_values = _parse_trials(ratings, src_ratings, problems)
    rating_values = ratings["rating"].map(_parse_int)
    for index, raw, value in zip(ratings.index, ratings["rating"], rating_values, strict=True):
        if raw == "":
            continue
        if pd.isna(value):
            problems.add(src_ratings, f"rating '{raw}' is not an integer", line=_line(index))
        elif not scale_min <= value <= scale_max:
            problems.add(src_ratings, f"rating '{raw}' is outside the scale "
                                      f"{scale_min}..{scale_max}", line=_line(index))
    _check_labels(ratings, "condition", conditions, src_ratings, problems)
    _check_labels(ratings, "item", items, src_ratings, problems)
    if trials is not None:
        _check_trials(ratings, trial_values, trials, src_ratings, problems)
    _check_duplicates(ratings, RATING_KEY, src_ratings, problems)
    per_participant = ratings[ratings["interaction"] != ""].groupby("participant")["interaction"]
    for pid, values in per_participant.unique().items():
        if len(values) > 1:
            problems.add(src_ratings, f"participant '{pid}' has more than one interaction: "
                                      f"{sorted(values)}")

    ids = sorted(set(ratings["participant"]) - {""})
    found_conditions = [c for c in dict.fromkeys(ratings["condition"]) if c]
    found_items = [i for i in dict.fromkeys(ratings["item"]) if i]
    design_conditions = tuple(conditions) if conditions is not None else tuple(found_conditions)
    design_items = tuple(items) if items is not None else tuple(found_items)
    found_trials = sorted({int(t) for t in trial_values.dropna()})
    design_trials = tuple(int(t) for t in trials) if trials is not None else tuple(found_trials)
    if len(design_conditions) < 2:
        problems.add(src_ratings, f"needs at least two conditions; found {list(design_conditions)}")
    if not ids:
        problems.add(src_ratings, "no ratings of included participants")
    elif len(ids) < MIN_PARTICIPANTS:
        problems.add(src_ratings, f"needs at least {MIN_PARTICIPANTS} participants, found "
                                  f"{len(ids)} ({', '.join(ids)})")
    typed = ratings.assign(trial=trial_values.astype("Int64"), rating=rating_values.astype("Int64"))
    _check_grid(typed, ids, {"condition": design_conditions, "trial": design_trials,
                             "item": design_items}, src_ratings, "rating", problems)

    if repeat is not None:
        _check_nonempty(repeat, REPEAT_COLUMNS, src_repeat, problems)
        repeat_trials = _parse_trials(repeat, src_repeat, problems)
        answers = _parse_yes_no(repeat, "would_repeat", src_repeat, problems)
        _check_labels(repeat, "condition", design_conditions, src_repeat, problems)
        _check_trials(repeat, repeat_trials, design_trials, src_repeat, problems)
        _check_duplicates(repeat, REPEAT_KEY, src_repeat, problems)
        typed_repeat = repeat.assign(trial=repeat_trials.astype("Int64"))
        _check_grid(typed_repeat, ids, {"condition": design_conditions, "trial": design_trials},
                    src_repeat, "would_repeat answer", problems)

    problems.raise_if_any()

    clean = typed[list(RATINGS_COLUMNS)].astype({"trial": int, "rating": int})
    clean = _sort_design(clean, design_conditions, design_items, RATING_KEY)
    clean_repeat = None
    if repeat is not None:
        clean_repeat = repeat.assign(trial=repeat_trials.astype(int),
                                     would_repeat=answers.astype(bool))[list(REPEAT_COLUMNS)]
        clean_repeat = _sort_design(clean_repeat, design_conditions, design_items, REPEAT_KEY)
    return StudyData(ratings=clean, conditions=design_conditions, items=design_items,
                     trials=design_trials, scale_min=scale_min, scale_max=scale_max,
                     repeat=clean_repeat, participants=demographics,
                     excluded=tuple(sorted(excluded)))


def load_study(
    ratings: str | Path,
    repeat: str | Path | None = None,
    participants: str | Path | None = None,
    **design,
) -> StudyData:
    """Read ``ratings.csv`` (and optionally ``repeat.csv``, ``participants.csv``), validated.

    ``design`` takes the keywords of ``validate_study`` (``scale_min``, ``scale_max``,
    ``conditions``, ``items``, ``trials``). Raises one ``ValueError`` listing every problem,
    including unreadable files.
    """
    problems = _Problems()
    frames = [None if p is None else _read_csv(p, problems) for p in (ratings, repeat,
                                                                      participants)]
    problems.raise_if_any()
    sources = tuple(str(p) if p is not None else name for p, name in
                    zip((ratings, repeat, participants),
                        ("ratings.csv", "repeat.csv", "participants.csv"), strict=True))
    return validate_study(frames[0], frames[1], frames[2], sources=sources, **design)
