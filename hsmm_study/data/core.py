"""The in-memory form of interaction data: :class:`Demonstration` and :class:`Dataset`."""

from __future__ import annotations

import dataclasses
import io
import os
import stat
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

#: Canonical interaction names, in the order of the source datasets' labels 0-3.
INTERACTIONS = ("hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump")
#: Units of the velocity features (``hsmm_study.data.features``): change per frame of the
#: (resampled) sequence, or per second (the per-frame change times that sequence's rate).
VELOCITY_UNITS = ("per_frame", "per_second")

_ALIASES = {
    "hand_wave": "hand_wave",
    "handwave": "hand_wave",
    "wave": "hand_wave",
    "waving": "hand_wave",
    "handshake": "handshake",
    "hand_shake": "handshake",
    "shake": "handshake",
    "rocket_fist_bump": "rocket_fist_bump",
    "rocket": "rocket_fist_bump",
    "rocket_fistbump": "rocket_fist_bump",
    "parachute_fist_bump": "parachute_fist_bump",
    "parachute": "parachute_fist_bump",
    "parachute_fistbump": "parachute_fist_bump",
}

SPLITS = ("train", "test")


def decoding_error(path: Path, error: UnicodeDecodeError, encoding: str | None,
                   option: str | None = "encoding") -> ValueError:
    """A ``ValueError`` naming the file, the line of the undecodable byte and the encoding to
    pass (``option``; None: there is no option, save the file as UTF-8) for a text file that
    is not in ``encoding`` (None: UTF-8)."""
    path = Path(path)
    with path.open("rb") as handle:
        head = handle.read(max(error.start, 0) + 4)
    line = head[: max(error.start, 0)].count(b"\n") + 1
    used = encoding or "utf-8"
    utf16 = head[:2] in (b"\xff\xfe", b"\xfe\xff")
    if option is None:
        hint = ("it looks like UTF-16" if utf16 else "it may be Latin-1 or Windows-1252") + (
            ": save it as UTF-8")
    elif utf16:
        hint = f"it starts with a UTF-16 byte-order mark: pass {option}=utf-16"
    else:
        hint = f"pass the file's encoding as {option}=..., e.g. {option}=latin-1"
    byte = error.object[error.start: error.start + 1] if error.object else b""
    return ValueError(f"{path} line {line}: not valid {used} text (byte {byte!r} at offset "
                      f"{error.start}); {hint}")


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
             (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
             (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def open_regular(path: Path, what: str = "input file") -> BinaryIO:
    """``path`` opened for reading in binary mode when it is a regular file (a symlink to one
    is followed); a missing file, a directory, FIFO, device or socket is a ``ValueError``
    naming it and ``what`` it should be. The file is opened without blocking and checked
    on the open descriptor, so a FIFO never hangs and ``/dev/zero`` is never read."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError as error:
        raise ValueError(f"{what} not found: {path.resolve()}") from error
    except OSError as error:
        raise ValueError(f"cannot open {what} {path}: {error.strerror}") from error
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise ValueError(f"{path} is {_kind(mode)}; the {what} must be a regular file "
                         "(FIFOs, devices and sockets are never read)")
    return os.fdopen(fd, "rb")


def regular_file(path: Path, what: str = "input file") -> Path:
    """``path`` when :func:`open_regular` accepts it (the ``ValueError`` otherwise)."""
    open_regular(path, what).close()
    return Path(path)


def unicode_error(path: Path, error: UnicodeError, encoding: str | None,
                  option: str | None = "encoding") -> ValueError:
    """The ``ValueError`` naming ``path`` for any failure to decode it: a
    ``UnicodeDecodeError`` through :func:`decoding_error` (line and byte), another
    ``UnicodeError`` (e.g. "UTF-16 stream does not start with BOM") with the encoding used."""
    if isinstance(error, UnicodeDecodeError):
        return decoding_error(path, error, encoding, option)
    hint = f"; pass the file's encoding as {option}=..." if option else ": save it as UTF-8"
    return ValueError(f"{path}: not valid {encoding or 'utf-8'} text ({error}){hint}")


def read_text(path: Path, encoding: str | None = None, option: str = "encoding",
              what: str = "input file") -> str:
    """The text of the regular file ``path`` (:func:`open_regular`) in ``encoding`` (None:
    UTF-8, a byte-order mark allowed); an undecodable file is a ``ValueError`` naming it
    (:func:`unicode_error`)."""
    try:
        with io.TextIOWrapper(open_regular(path, what), encoding=encoding or "utf-8-sig") as text:
            return text.read()  # universal newlines, as Path.read_text
    except UnicodeError as error:
        raise unicode_error(path, error, encoding, option) from error
    except LookupError as error:
        raise ValueError(f"{path}: unknown {option} {encoding!r} ({error})") from error


def read_lines(path: Path, what: str) -> tuple[list[str], bool]:
    """The lines of the UTF-8 text file ``path`` (:func:`read_text`) without their newlines,
    and whether the last one ended with a newline (a file cut mid-write does not)."""
    text = read_text(path, option=None, what=what)
    lines = text.split("\n")
    ends_with_newline = text.endswith("\n")
    return (lines[:-1] if ends_with_newline else lines), ends_with_newline


def normalise_interaction(label: Any) -> str:
    """Map a label of any source (name, alias or index 0-3, also as text) to its canonical name.

    >>> normalise_interaction("Rocket")
    'rocket_fist_bump'
    >>> normalise_interaction(1.0)
    'handshake'
    """
    if isinstance(label, bool):
        raise TypeError(f"interaction label must be a name or an index 0-3, found bool {label!r}")
    if isinstance(label, int | float | np.integer | np.floating):
        value = float(label)
        if value.is_integer() and 0 <= value < len(INTERACTIONS):
            return INTERACTIONS[int(value)]
        raise ValueError(
            f"interaction index {value:g} is not one of 0..{len(INTERACTIONS) - 1} {INTERACTIONS}"
        )
    if not isinstance(label, str):
        raise TypeError(
            f"interaction label must be a str or an index, found {type(label).__name__}"
        )
    key = label.strip().lower().replace("-", "_").replace(" ", "_")
    if key.isascii() and key.isdigit() and int(key) < len(INTERACTIONS):  # "3" from a CSV
        return INTERACTIONS[int(key)]
    if key not in _ALIASES:
        raise ValueError(
            f"unknown interaction {label!r}: expected one of {INTERACTIONS} "
            f"or an alias {sorted(_ALIASES)}"
        )
    return _ALIASES[key]


def _as_frames(name: str, role: str, values: Any) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.ndim != 2:
        raise ValueError(
            f"demo {name!r}: {role} must be a 2-D array (frames, values), found shape {array.shape}"
        )
    bad = ~np.isfinite(array).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"demo {name!r}: {role} has non-finite values in {int(bad.sum())} frames, "
            f"first at row {row}: {array[row].tolist()}"
        )
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One recorded interaction: leader frames and (optionally) follower frames.

    ``segments`` holds ground-truth segment indices per frame (synthetic data);
    ``frame_labels`` per-frame activity labels of sources that have them (0 = active,
    1 = not active, as in the Bütepage human-robot files). Both are ``None`` otherwise.
    """

    leader: np.ndarray
    follower: np.ndarray | None
    interaction: str
    split: str | None
    rate_hz: float
    source_id: str
    leader_columns: tuple[str, ...]
    follower_columns: tuple[str, ...] = ()
    segments: np.ndarray | None = None
    frame_labels: np.ndarray | None = None

    def __post_init__(self) -> None:
        name = self.source_id
        set_ = object.__setattr__
        set_(self, "interaction", normalise_interaction(self.interaction))
        if self.split not in (None, *SPLITS):
            raise ValueError(
                f"demo {name!r}: split must be 'train', 'test' or None, found {self.split!r}"
            )
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(
                f"demo {name!r}: rate_hz must be a positive number, found {self.rate_hz!r}"
            )
        set_(self, "rate_hz", float(self.rate_hz))
        leader = _as_frames(name, "leader", self.leader)
        set_(self, "leader", leader)
        set_(self, "leader_columns", tuple(self.leader_columns))
        if len(self.leader_columns) != leader.shape[1]:
            raise ValueError(
                f"demo {name!r}: {len(self.leader_columns)} leader_columns for "
                f"{leader.shape[1]} leader values per frame"
            )
        n_frames = leader.shape[0]
        if n_frames == 0:
            raise ValueError(f"demo {name!r} has no frames")
        set_(self, "follower_columns", tuple(self.follower_columns))
        if self.follower is not None:
            follower = _as_frames(name, "follower", self.follower)
            set_(self, "follower", follower)
            if follower.shape[0] != n_frames:
                raise ValueError(
                    f"demo {name!r}: leader has {n_frames} frames but follower has "
                    f"{follower.shape[0]}"
                )
            if len(self.follower_columns) != follower.shape[1]:
                raise ValueError(
                    f"demo {name!r}: {len(self.follower_columns)} follower_columns for "
                    f"{follower.shape[1]} follower values per frame"
                )
        elif self.follower_columns:
            raise ValueError(f"demo {name!r}: follower_columns given without follower frames")
        for attr in ("segments", "frame_labels"):
            labels = getattr(self, attr)
            if labels is None:
                continue
            labels = np.array(labels)
            if labels.shape != (n_frames,) or not np.issubdtype(labels.dtype, np.integer):
                raise ValueError(
                    f"demo {name!r}: {attr} must be integers of shape ({n_frames},), "
                    f"found {labels.dtype} {labels.shape}"
                )
            labels.setflags(write=False)
            set_(self, attr, labels)

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.leader.shape[0])

    def replace(self, **changes: Any) -> Demonstration:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Dataset:
    """A named collection of demonstrations with its metadata."""

    name: str
    demos: tuple[Demonstration, ...]
    rate_hz: float | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        demos = tuple(self.demos)
        for demo in demos:
            if not isinstance(demo, Demonstration):
                raise TypeError(
                    f"dataset {self.name!r}: demos must be Demonstration objects, found "
                    f"{type(demo).__name__}"
                )
        object.__setattr__(self, "demos", demos)
        if self.rate_hz is None:
            rates = {d.rate_hz for d in demos}
            object.__setattr__(self, "rate_hz", rates.pop() if len(rates) == 1 else None)
        object.__setattr__(self, "metadata", dict(self.metadata))

    def __len__(self) -> int:
        return len(self.demos)

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self.demos)

    def __getitem__(self, index: int) -> Demonstration:
        return self.demos[index]

    @property
    def interactions(self) -> tuple[str, ...]:
        """Interactions present, in canonical order."""
        present = {d.interaction for d in self.demos}
        return tuple(name for name in INTERACTIONS if name in present)

    def by_interaction(self) -> dict[str, list[Demonstration]]:
        """Demonstrations grouped by interaction (canonical order, file order within)."""
        groups: dict[str, list[Demonstration]] = {name: [] for name in self.interactions}
        for demo in self.demos:
            groups[demo.interaction].append(demo)
        return groups

    def split(self, which: str) -> Dataset:
        """The demonstrations whose ``split`` is ``which`` ("train" or "test")."""
        if which not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, found {which!r}")
        return self.with_demos(d for d in self.demos if d.split == which)

    def with_demos(self, demos: Iterable[Demonstration]) -> Dataset:
        """The same dataset (name, metadata) holding other demonstrations."""
        return Dataset(self.name, tuple(demos), self.rate_hz, self.metadata)

    def counts(self) -> dict[tuple[str, str | None], int]:
        """Number of demonstrations per (interaction, split)."""
        out: dict[tuple[str, str | None], int] = {}
        for demo in self.demos:
            key = (demo.interaction, demo.split)
            out[key] = out.get(key, 0) + 1
        return out


def check_min_length(
    demos: Iterable[Demonstration], min_length: int, where: str, reason: str | None = None
) -> None:
    """Raise, naming the demo's ``source_id``, when it has fewer than ``min_length`` frames.

    ``reason`` names the requirement (default ``min_length=<n>``), e.g. ``"n_states=8"``
    before fitting: ``"demo 'rocket-03' has 4 frames; n_states=8 needs at least 8"``.
    """
    reason = f"min_length={min_length}" if reason is None else reason
    for demo in demos:
        if demo.n_frames < min_length:
            raise ValueError(
                f"{where}: demo {demo.source_id!r} has {demo.n_frames} frames; "
                f"{reason} needs at least {min_length}"
            )


def arm_columns(prefix: str = "right") -> tuple[str, ...]:
    """Column names of shoulder, elbow and wrist xyz: ``right_shoulder_x`` ... ``right_wrist_z``."""
    return tuple(
        f"{prefix}_{joint}_{axis}" for joint in ("shoulder", "elbow", "wrist") for axis in "xyz"
    )


def existing_path(path: Path, expected: str) -> Path:
    """``path`` when it exists, else a ValueError naming it resolved and what belongs there."""
    if not path.exists():
        raise ValueError(f"dataset path {path.resolve()} does not exist; expected {expected}")
    return path


def paired_demo(frames: np.ndarray, n_leader: int, **fields: Any) -> Demonstration:
    """The demonstration of ``frames`` (T, d): the leader's ``n_leader`` columns, then the
    follower's (a published file's one array per trajectory); ``fields`` are the rest."""
    return Demonstration(leader=frames[:, :n_leader], follower=frames[:, n_leader:], **fields)
