"""Readers of the Bütepage et al. data: the preprocessed human-robot ``traj_data.npz`` and the
human-human motion-capture CSVs with their segmentation files.

Human-human layout under ``root``: ``p1/ACTION_s1_TRIAL.csv``, ``p2/ACTION_s2_TRIAL.csv``
and ``segmentation/ACTION_TRIAL.npy`` for ACTION in hand_wave, hand_shake, rocket,
parachute and TRIAL 1, 2. A CSV has a header of comma-joined column names, then one row
per frame; column 0 is time; a name whose third-last character is ``P`` is a position
column (3 per joint, axes X, Y, Z in that order, the axis being the name's last
character), ``Q`` a quaternion column (4 per joint). Positions are Y-up metres and are
reordered to (z, -x, y) so that z is up. The arm joints RightArm, RightForeArm, RightHand
become ``right_shoulder``, ``right_elbow``, ``right_wrist``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import MISSING

from hsmm_study.config_rules import fraction, rule
from hsmm_study.data.core import (
    INTERACTIONS,
    Dataset,
    Demonstration,
    arm_columns,
    check_min_length,
    existing_path,
    open_regular,
    paired_demo,
    read_lines,
)
from hsmm_study.data.registry import DatasetEntry, DatasetSchema
from hsmm_study.data.safe_npz import TrajDataConfig, load_train_test, numeric_array

logger = logging.getLogger(__name__)

#: Joint order of the human-human recordings.
HH_JOINTS = (
    "Root", "Hips", "LeftThigh", "LeftShin", "LeftFoot", "LeftToe", "LeftToeTip",
    "RightThigh", "RightShin", "RightFoot", "RightToe", "RightToeTip",
    "Spine1", "Spine2", "Spine3", "Spine4", "LeftShoulder", "LeftArm", "LeftForeArm",
    "LeftHand", "Neck", "Head", "RightShoulder", "RightArm", "RightForeArm", "RightHand",
)  # fmt: skip
HH_ARM_JOINTS = ("RightArm", "RightForeArm", "RightHand")
#: File-name action -> canonical interaction.
HH_ACTIONS = {
    "hand_wave": "hand_wave",
    "hand_shake": "handshake",
    "rocket": "rocket_fist_bump",
    "parachute": "parachute_fist_bump",
}
HH_TRIALS = (1, 2)
HR_RATE_HZ = 40.0
#: Column names of the YuMi robot's right-arm joints in the human-robot files.
YUMI_COLUMNS = tuple(f"yumi_joint_{i}" for i in range(1, 8))


# --------------------------------------------------------------------------- human-robot npz
def read_buetepage_hr(
    path: str | Path,
    rate_hz: float = HR_RATE_HZ,
    trim_inactive: bool = False,
    min_length: int = 2,
) -> Dataset:
    """The preprocessed human-robot file: the human's arm leads, the YuMi arm follows.

    Labels are one-hot per frame (T, 5): four interactions and "not active". Each
    trajectory must have exactly one active interaction; ``frame_labels`` is 0 on active
    and 1 on not-active frames. ``trim_inactive`` drops the not-active frames (logged).
    """
    path = Path(path)
    demos, trimmed = [], 0
    for split, (data, labels) in load_train_test(path).items():
        for i, (trajectory, onehot) in enumerate(zip(data, labels, strict=True)):
            where = f"{path} {split}[{i}]"
            trajectory = numeric_array(trajectory, f"{path} member {split}_data[{i}]")
            onehot = numeric_array(onehot, f"{path} member {split}_labels[{i}]")
            if trajectory.ndim != 2 or trajectory.shape[1] != 16:
                raise ValueError(f"{where}: data has shape {trajectory.shape}; expected (T, 16)")
            if onehot.shape != (len(trajectory), 5):
                raise ValueError(
                    f"{where}: labels have shape {onehot.shape}; expected ({len(trajectory)}, 5)"
                )
            interaction, inactive = _interaction_from_onehot(onehot, where)
            if trim_inactive:
                keep = ~inactive
                trimmed += int(inactive.sum())
                trajectory, inactive = trajectory[keep], inactive[keep]
            demos.append(paired_demo(trajectory, 9, interaction=interaction, split=split,
                                     rate_hz=rate_hz, source_id=f"buetepage_hr-{split}-{i:03d}",
                                     leader_columns=arm_columns(), follower_columns=YUMI_COLUMNS,
                                     frame_labels=inactive.astype(np.int64)))
    if trim_inactive:
        logger.info(
            "%s: trimmed %d not-active frames in %d trajectories", path, trimmed, len(demos)
        )
    check_min_length(demos, min_length, str(path))
    return Dataset("buetepage_hr", tuple(demos), rate_hz, {"path": str(path)})


def _interaction_from_onehot(onehot: np.ndarray, where: str) -> tuple[str, np.ndarray]:
    bad = ~(np.isin(onehot, (0.0, 1.0)).all(axis=1) & (onehot.sum(axis=1) == 1.0))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{where}: label row {row} is not one-hot: {onehot[row].tolist()}")
    classes = onehot.argmax(axis=1)
    inactive = classes == 4
    active = np.unique(classes[~inactive])
    if len(active) != 1:
        raise ValueError(
            f"{where}: labels name {len(active)} interactions {active.tolist()}; expected "
            f"exactly one of 0..3 plus 'not active' (4)"
        )
    return INTERACTIONS[int(active[0])], inactive


# --------------------------------------------------------------------------- segmentation
@dataclass(frozen=True)
class HHSegment:
    """One interaction in a human-human recording: frames [start, stop) of ``trial``."""

    interaction: str
    action: str
    trial: int
    start: int
    stop: int
    split: str


def read_hh_segmentation(folder: str | Path, train_fraction: float = 0.8) -> list[HHSegment]:
    """All segments of ``folder/ACTION_TRIAL.npy``; per action the first 80 % are "train".

    Segments of trials 1 and 2 of an action are taken in that order.
    """
    folder = Path(folder)
    expected = [f"{action}_{trial}.npy" for action in HH_ACTIONS for trial in HH_TRIALS]
    absent = [name for name in expected if not (folder / name).exists()]
    if absent:
        raise ValueError(
            f"segmentation folder {folder.resolve()} lacks {absent}; expected {expected}"
        )
    out = []
    for action, interaction in HH_ACTIONS.items():
        rows = []
        for trial in HH_TRIALS:
            path = folder / f"{action}_{trial}.npy"
            try:
                with open_regular(path, "segmentation file") as handle:
                    segments = np.load(handle, allow_pickle=False)
            except ValueError as error:  # an object array: loading it would run a pickle
                raise ValueError(
                    f"{path}: holds pickled objects ({error}); expected an integer array "
                    "(n, 2) of [start, stop) frames, and pickles are never loaded"
                ) from error
            except OSError as error:
                raise ValueError(f"{path}: not a .npy array ({error})") from error
            if (
                segments.ndim != 2
                or segments.shape[1] != 2
                or not np.issubdtype(segments.dtype, np.integer)
            ):
                raise ValueError(
                    f"{path}: expected an integer array (n, 2) of [start, stop) frames, found "
                    f"{segments.dtype} {segments.shape}"
                )
            for k, (start, stop) in enumerate(segments.tolist()):
                previous_stop = rows[-1][2] if rows and rows[-1][0] == trial else -1
                if not start < stop or start < 0 or start < previous_stop:
                    raise ValueError(
                        f"{path} row {k}: segment [{start}, {stop}) is empty, negative or "
                        f"overlaps the previous one; expected sorted disjoint segments"
                    )
                rows.append((trial, start, stop))
        n_train = int(np.floor(train_fraction * len(rows) + 1e-9))
        for k, (trial, start, stop) in enumerate(rows):
            split = "train" if k < n_train else "test"
            out.append(HHSegment(interaction, action, trial, start, stop, split))
    return out


# --------------------------------------------------------------------------- human-human CSV
@dataclass(frozen=True, eq=False)
class HHRecording:
    """One human-human CSV: time (T,) and z-up joint positions (T, 26, 3) in metres."""

    path: Path
    time: np.ndarray
    positions: np.ndarray

    def arm(self) -> np.ndarray:
        """Right shoulder (RightArm), elbow (RightForeArm), wrist (RightHand): (T, 9)."""
        index = [HH_JOINTS.index(joint) for joint in HH_ARM_JOINTS]
        return self.positions[:, index].reshape(len(self.time), 9)


def _parse_header(header: str, path: Path) -> list[int]:
    names = [name.strip() for name in header.split(",")]
    position = []
    for column, name in enumerate(names[1:], start=1):
        kind = name[-3] if len(name) >= 3 else ""
        if kind == "P":
            position.append(column)
        elif kind != "Q":
            raise ValueError(
                f"{path} line 1: unknown column {column} {name!r}; expected time first, then "
                f"position (third-last character 'P') or quaternion ('Q') columns"
            )
    if len(position) != 3 * len(HH_JOINTS):
        raise ValueError(
            f"{path} line 1: {len(position)} position columns; expected "
            f"{3 * len(HH_JOINTS)} (3 for each of the {len(HH_JOINTS)} joints {HH_JOINTS})"
        )
    for j in range(len(HH_JOINTS)):
        axes = "".join(names[c][-1].upper() for c in position[3 * j : 3 * j + 3])
        if axes != "XYZ":
            raise ValueError(
                f"{path} line 1: position columns of joint {HH_JOINTS[j]} end in {axes!r}; "
                f"expected X, Y, Z in that order"
            )
    return position


def read_hh_csv(path: str | Path, repair_truncated: bool = True) -> HHRecording:
    """Parse one human-human CSV (see the module docstring).

    A last line without a newline and with too few fields is a truncated write: dropped
    with a warning naming the file and line when ``repair_truncated``, else an error. A
    last row with all its fields but no newline is kept with a warning (a cut inside its
    last number keeps the field count). Any other malformed row is an error naming the
    file and line.
    """
    path = Path(path)
    lines, ends_with_newline = read_lines(path, "human-human CSV")
    if not lines or not lines[0].strip():
        raise ValueError(f"{path}: empty file; expected a header row")
    position = _parse_header(lines[0], path)
    n_columns = lines[0].count(",") + 1
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != n_columns:
            if (
                number == len(lines)
                and not ends_with_newline
                and repair_truncated
                and len(fields) < n_columns
            ):
                logger.warning(
                    "%s line %d is truncated (%d of %d fields); dropped 1 incomplete last line",
                    path,
                    number,
                    len(fields),
                    n_columns,
                )
                break
            raise ValueError(
                f"{path} line {number}: {len(fields)} fields; the header has {n_columns}"
            )
        try:
            values = np.array(fields, dtype=float)
        except ValueError as error:
            raise ValueError(f"{path} line {number}: non-numeric value ({error})") from error
        if not np.isfinite(values).all():
            column = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(f"{path} line {number}: non-finite value in column {column}")
        rows.append(values)
    if not rows:
        raise ValueError(f"{path}: no frames after the header")
    if not ends_with_newline and len(rows) == len(lines) - 1:
        logger.warning(
            "%s line %d: the file ends without a newline; the row was read as written, but "
            "if the file was cut off its last value may be incomplete", path, len(lines)
        )
    table = np.vstack(rows)
    xyz = table[:, position].reshape(len(table), len(HH_JOINTS), 3)
    z_up = np.stack([xyz[..., 2], -xyz[..., 0], xyz[..., 1]], axis=-1)
    return HHRecording(path, table[:, 0], z_up)


def hh_files(root: str | Path) -> dict[tuple[str, int], tuple[Path, Path]]:
    """The expected (p1, p2) CSV paths per (action, trial) under ``root``."""
    root = Path(root)
    return {
        (action, trial): (
            root / "p1" / f"{action}_s1_{trial}.csv",
            root / "p2" / f"{action}_s2_{trial}.csv",
        )
        for action in HH_ACTIONS
        for trial in HH_TRIALS
    }


def read_buetepage_hh(
    root: str | Path,
    rate_hz: float,
    segmentation: str | Path | None = None,
    downsample: int = 1,
    train_fraction: float = 0.8,
    relative: bool = True,
    repair_truncated: bool = True,
    min_length: int = 2,
) -> Dataset:
    """Person 1 leads, person 2 follows; one demonstration per segment.

    ``rate_hz`` is the frame rate of the CSV files (the segmentation files do not state it).
    ``relative`` expresses each person's arm relative to their own right shoulder at the
    segment's first frame; ``downsample`` keeps every n-th frame (the demos get
    ``rate_hz / downsample``).
    """
    root = Path(root)
    if downsample < 1:
        raise ValueError(f"downsample must be >= 1, found {downsample}")
    folder = Path(segmentation) if segmentation is not None else root / "segmentation"
    segments = read_hh_segmentation(folder, train_fraction)
    files = hh_files(root)
    absent = [str(p) for pair in files.values() for p in pair if not p.exists()]
    if absent:
        raise ValueError(
            f"Bütepage human-human CSVs missing under {root.resolve()}: {len(absent)} of "
            f"{2 * len(files)} files, e.g. {absent[0]}; expected p1/ACTION_s1_TRIAL.csv and "
            f"p2/ACTION_s2_TRIAL.csv for ACTION in {tuple(HH_ACTIONS)} and TRIAL in {HH_TRIALS}"
        )
    recordings = {}
    demos = []
    counter: dict[str, int] = {}
    for segment in segments:
        key = (segment.action, segment.trial)
        if key not in recordings:
            p1 = read_hh_csv(files[key][0], repair_truncated)
            p2 = read_hh_csv(files[key][1], repair_truncated)
            if len(p1.time) != len(p2.time):
                raise ValueError(
                    f"{p1.path} has {len(p1.time)} frames but {p2.path} has {len(p2.time)}"
                )
            recordings[key] = (p1, p2)
        p1, p2 = recordings[key]
        if segment.stop > len(p1.time):
            raise ValueError(
                f"segment [{segment.start}, {segment.stop}) of {segment.action}_{segment.trial} "
                f"ends after the {len(p1.time)} frames of {p1.path}"
            )
        arms = []
        for recording in (p1, p2):
            arm = recording.arm()[segment.start : segment.stop : downsample]
            if relative:
                arm = arm - np.tile(arm[0, :3], 3)
            arms.append(arm)
        index = counter.get(segment.action, 0)
        counter[segment.action] = index + 1
        demos.append(
            Demonstration(
                leader=arms[0],
                follower=arms[1],
                interaction=segment.interaction,
                split=segment.split,
                rate_hz=rate_hz / downsample,
                source_id=f"buetepage_hh-{segment.action}-{segment.trial}-{index:03d}",
                leader_columns=arm_columns(),
                follower_columns=arm_columns(),
            )
        )
    check_min_length(demos, min_length, str(root))
    return Dataset("buetepage_hh", tuple(demos), rate_hz / downsample, {"root": str(root)})



# --------------------------------------------------------------------------- the datasets
@dataclass
class BuetepageHHDatasetConfig(DatasetSchema):
    """Bütepage human-human CSVs under ``root`` (p1/, p2/) with their segmentation files."""

    name: str = "buetepage_hh"
    root: str = MISSING
    segmentation: str = "../shared/data/buetepage_hh/segmentation"
    rate_hz: float = rule(MISSING, above=0)
    downsample: int = rule(1, at_least=1)
    train_fraction: float = fraction(0.8)
    relative: bool = True
    repair_truncated: bool = True


@dataclass
class BuetepageHRDatasetConfig(TrajDataConfig):
    """The preprocessed Bütepage human-robot file ``root/file``."""

    name: str = "buetepage_hr"
    root: str = "../shared/data/buetepage_hr"
    rate_hz: float = rule(HR_RATE_HZ, above=0)
    trim_inactive: bool = False


def _hh_inputs(cfg: BuetepageHHDatasetConfig) -> list[Path]:
    root = Path(cfg.root)
    segmentation = Path(cfg.segmentation) if cfg.segmentation else root / "segmentation"
    return [path for (action, trial), pair in hh_files(root).items()
            for path in (*pair, segmentation / f"{action}_{trial}.npy")]


def _load_hh(cfg: BuetepageHHDatasetConfig) -> Dataset:
    existing_path(Path(cfg.root), "p1/ACTION_s1_TRIAL.csv and p2/ACTION_s2_TRIAL.csv")
    return read_buetepage_hh(cfg.root, rate_hz=cfg.rate_hz, segmentation=cfg.segmentation,
                             downsample=cfg.downsample, train_fraction=cfg.train_fraction,
                             relative=cfg.relative, repair_truncated=cfg.repair_truncated,
                             min_length=cfg.min_length)


def _load_hr(cfg: BuetepageHRDatasetConfig) -> Dataset:
    path = cfg.existing_file("Bütepage")
    return read_buetepage_hr(path, cfg.rate_hz, cfg.trim_inactive, cfg.min_length)


DATASETS = (
    DatasetEntry("buetepage_hh", BuetepageHHDatasetConfig, _load_hh, _hh_inputs,
                 "Bütepage et al. human-human recordings (user-supplied)"),
    # the follower is the YuMi arm's joint angles (radians, ../shared/data/README.md)
    DatasetEntry("buetepage_hr", BuetepageHRDatasetConfig, _load_hr,
                 BuetepageHRDatasetConfig.input_files,
                 "Bütepage et al. human-robot data (`../shared/data/buetepage_hr`)",
                 units="rad"),
)
