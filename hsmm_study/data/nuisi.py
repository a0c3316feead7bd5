"""Readers of the NuiSI dataset: the preprocessed ``traj_data.npz`` and raw Nuitrack text.

Raw Nuitrack lines are ``frame, unix_ms, n_joints`` followed, when ``n_joints`` is 25, by
25 joints x 8 values (type, confidence, projective x, y, depth, real x, y, z in mm).
The published preprocessing reorders real xyz to (z, -x, y), scales to metres and
expresses right shoulder, elbow and wrist in a body frame fixed at each segment's first
frame (see :func:`body_frame_arm`).

Truncated last line: a final line without a newline whose field count is wrong (the file
was cut off while being written) is dropped with a warning naming the file and line when
``repair_truncated=True`` (the default); with ``False`` it is an error. A complete-looking
last line without a newline is kept with a warning (a cut inside its last number keeps
the field count). Any other malformed line is always an error naming the file and line.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hsmm_study.config_rules import fraction, rule
from hsmm_study.data.core import (
    Dataset,
    Demonstration,
    arm_columns,
    check_min_length,
    existing_path,
    normalise_interaction,
    paired_demo,
    read_lines,
)
from hsmm_study.data.registry import DatasetEntry, DatasetSchema, GlitchFilterKeys
from hsmm_study.data.safe_npz import TrajDataConfig, load_train_test, numeric_array

logger = logging.getLogger(__name__)

N_JOINTS = 25
VALUES_PER_JOINT = 8
#: Nuitrack joint indices used by the preprocessing.
JOINT = {
    "waist": 4,
    "left_shoulder": 6,
    "right_collar": 11,
    "right_shoulder": 12,
    "right_elbow": 13,
    "right_wrist": 14,
}
#: Frame rate of the NuiSI recordings (RealSense D435 with Nuitrack), about 29.4 Hz.
NUISI_RATE_HZ = 29.4
#: [start, stop) frames of the rocket fist bump session in ``raw/Rocket_p*.txt``.
ROCKET_SEGMENTS = (
    (110, 310), (340, 550), (570, 750), (770, 920), (940, 1120), (1140, 1300),
    (1310, 1470), (1500, 1640), (1680, 1815), (1840, 2000), (2030, 2240), (2290, 2500),
)  # fmt: skip


def read_nuisi_npz(
    path: str | Path, rate_hz: float = NUISI_RATE_HZ, min_length: int = 2
) -> Dataset:
    """The preprocessed NuiSI file: person 1 is the leader, person 2 the follower."""
    path = Path(path)
    columns = arm_columns()
    demos = []
    for split, (data, labels) in load_train_test(path).items():
        labels = np.asarray(labels)
        for i, (trajectory, label) in enumerate(zip(data, labels, strict=True)):
            trajectory = numeric_array(trajectory, f"{path} member {split}_data[{i}]")
            if trajectory.ndim != 2 or trajectory.shape[1] != 18:
                raise ValueError(
                    f"{path}: {split}_data[{i}] has shape {trajectory.shape}; expected (T, 18)"
                )
            try:
                interaction = normalise_interaction(label)
            except (ValueError, TypeError) as error:
                raise ValueError(f"{path}: {split}_labels[{i}]: {error}") from error
            demos.append(paired_demo(trajectory, 9, interaction=interaction, split=split,
                                     rate_hz=rate_hz, source_id=f"nuisi-{split}-{i:03d}",
                                     leader_columns=columns, follower_columns=columns))
    check_min_length(demos, min_length, str(path))
    return Dataset("nuisi", tuple(demos), rate_hz, {"path": str(path)})


@dataclass(frozen=True, eq=False)
class NuitrackRecording:
    """One raw Nuitrack file: per line the frame index, time, and 25 joints x 8 values.

    ``joints`` is NaN on frames without a skeleton (``has_skeleton`` False: joint count 0,
    or every joint at real xyz (0, 0, 0)); ``lines``
    holds each frame's 1-based line number in ``path``.
    """

    path: Path
    frame_index: np.ndarray
    time_ms: np.ndarray
    joints: np.ndarray
    has_skeleton: np.ndarray
    lines: np.ndarray

    def real_positions_m(self, start: int, stop: int) -> np.ndarray:
        """Real xyz (T, 25, 3) of frames [start, stop), reordered to (z, -x, y) and in metres."""
        real = self.joints[start:stop, :, 5:8]
        return np.stack([real[..., 2], -real[..., 0], real[..., 1]], axis=-1) / 1000.0


def read_nuitrack_raw(path: str | Path, repair_truncated: bool = True) -> NuitrackRecording:
    """Parse a raw Nuitrack text file (see the module docstring for the format and repairs)."""
    path = Path(path)
    lines, ends_with_newline = read_lines(path, "raw Nuitrack file")
    full = 3 + N_JOINTS * VALUES_PER_JOINT
    frames, times, joints, skeleton, line_numbers = [], [], [], [], []
    for number, line in enumerate(lines, start=1):
        fields = line.split(",")
        is_last = number == len(lines)
        problem = None
        if len(fields) < 3:
            problem = f"{len(fields)} fields, expected 3 or {full}"
        else:
            try:
                count = int(fields[2])
            except ValueError:
                problem = f"joint count {fields[2]!r} is not an integer"
            else:
                expected = 3 if count == 0 else full
                if count not in (0, N_JOINTS):
                    problem = f"joint count {count}, expected 0 or {N_JOINTS}"
                elif len(fields) != expected:
                    problem = f"{len(fields)} fields for joint count {count}, expected {expected}"
        if problem is not None:
            if is_last and not ends_with_newline and repair_truncated:
                logger.warning(
                    "%s line %d is truncated (%s); dropped 1 incomplete last line",
                    path,
                    number,
                    problem,
                )
                break
            raise ValueError(f"{path} line {number}: {problem}")
        try:
            values = np.array(fields, dtype=float)
        except ValueError as error:
            raise ValueError(f"{path} line {number}: non-numeric value ({error})") from error
        if not np.isfinite(values).all():
            raise ValueError(f"{path} line {number}: non-finite value")
        frames.append(int(values[0]))
        times.append(values[1])
        line_numbers.append(number)
        if count == N_JOINTS:
            block = values[3:].reshape(N_JOINTS, VALUES_PER_JOINT)
            types = block[:, 0]
            if not np.array_equal(types, np.arange(N_JOINTS)):
                bad = int(np.flatnonzero(types != np.arange(N_JOINTS))[0])
                raise ValueError(
                    f"{path} line {number}: joint slot {bad} has joint type {types[bad]:g}; "
                    f"expected the 25 Nuitrack joints in order 0..24"
                )
            tracked = bool(block[:, 5:8].any())  # all real xyz 0: Nuitrack lost the person
            joints.append(block if tracked else np.full_like(block, np.nan))
            skeleton.append(tracked)
        else:
            joints.append(np.full((N_JOINTS, VALUES_PER_JOINT), np.nan))
            skeleton.append(False)
    if not frames:
        raise ValueError(f"{path}: no frames")
    if not ends_with_newline and line_numbers[-1] == len(lines):
        logger.warning(
            "%s line %d: the file ends without a newline; the line was read as written, but "
            "if the file was cut off its last value may be incomplete", path, len(lines)
        )
    frame_index = np.array(frames)
    if not np.array_equal(frame_index, np.arange(len(frame_index))):
        bad = int(np.flatnonzero(frame_index != np.arange(len(frame_index)))[0])
        raise ValueError(
            f"{path} line {line_numbers[bad]}: frame index {frame_index[bad]}, expected {bad} "
            f"(frames must be contiguous from 0)"
        )
    return NuitrackRecording(
        path, frame_index, np.array(times), np.stack(joints), np.array(skeleton),
        np.array(line_numbers),
    )  # fmt: skip


def _first_frames(recording: NuitrackRecording, n: int) -> NuitrackRecording:
    return NuitrackRecording(recording.path, recording.frame_index[:n], recording.time_ms[:n],
                             recording.joints[:n], recording.has_skeleton[:n],
                             recording.lines[:n])


def body_frame_arm(positions: np.ndarray) -> np.ndarray:
    """Right shoulder, elbow, wrist (T, 9) in the body frame of the first frame.

    ``positions`` (T, 25, 3) are z-up metres. At frame 0: y = left - right shoulder,
    x = (waist - right shoulder) x y, z = x x y, each normalised; origin at the right collar.
    """
    first = positions[0]
    y = first[JOINT["left_shoulder"]] - first[JOINT["right_shoulder"]]
    y = y / np.linalg.norm(y)
    x = np.cross(first[JOINT["waist"]] - first[JOINT["right_shoulder"]], y)
    x = x / np.linalg.norm(x)
    z = np.cross(x, y)
    z = z / np.linalg.norm(z)
    rotation = np.stack([x, y, z], axis=1)
    arm = positions[:, [JOINT["right_shoulder"], JOINT["right_elbow"], JOINT["right_wrist"]]]
    return ((arm - first[JOINT["right_collar"]]) @ rotation).reshape(len(positions), 9)


def check_segments(segments) -> None:
    """Each of ``segments`` (``dataset.segments``) is a [start, stop) pair of frames with
    start < stop, and none repeats another; else a ValueError naming the segment."""
    seen: dict[tuple[int, int], int] = {}
    for i, segment in enumerate(segments):
        where = f"dataset.segments[{i}] {list(segment)}"
        if len(segment) != 2:
            raise ValueError(f"{where}: expected [start, stop) frames, two numbers")
        start, stop = (int(v) for v in segment)
        if start == stop:
            raise ValueError(f"{where} is empty: start equals stop; a segment is the frames "
                             "[start, stop) with start < stop")
        if start > stop:
            raise ValueError(f"{where} is reversed: start {start} is after stop {stop}; a "
                             "segment is the frames [start, stop) with start < stop")
        if (start, stop) in seen:
            raise ValueError(f"{where} repeats dataset.segments[{seen[start, stop]}]: each "
                             "segment would be loaded twice")
        seen[start, stop] = i


def rebuild_segments(
    leader: NuitrackRecording,
    follower: NuitrackRecording,
    segments: tuple[tuple[int, int], ...] | list,
    interaction: str,
    train_fraction: float = 0.8,
    rate_hz: float = NUISI_RATE_HZ,
    repair_truncated: bool = False,
) -> list[Demonstration]:
    """Cut two synchronous recordings into demonstrations; first ``train_fraction`` are train.

    ``repair_truncated``: when one file has frames the other lacks at its end (a cut file,
    whose incomplete last line was dropped) and the frames both have share their timestamps,
    both are trimmed to those frames, with a warning naming both files.
    """
    interaction = normalise_interaction(interaction)
    n_common = min(len(leader.time_ms), len(follower.time_ms))
    if (repair_truncated and len(leader.time_ms) != len(follower.time_ms)
            and np.array_equal(leader.time_ms[:n_common], follower.time_ms[:n_common])):
        longer, shorter = ((leader, follower) if len(leader.time_ms) > n_common
                           else (follower, leader))
        logger.warning(
            "%s has %d frames and %s %d: trimmed both to the %d frames both have (their "
            "timestamps agree; the shorter file was cut off)", longer.path,
            len(longer.time_ms), shorter.path, len(shorter.time_ms), n_common)
        leader, follower = _first_frames(leader, n_common), _first_frames(follower, n_common)
    if len(leader.time_ms) != len(follower.time_ms) or not np.array_equal(
        leader.time_ms, follower.time_ms
    ):
        raise ValueError(
            f"{leader.path} and {follower.path} are not synchronous: {len(leader.time_ms)} and "
            f"{len(follower.time_ms)} frames with different timestamps"
        )
    check_segments(segments)
    n_train = int(np.floor(train_fraction * len(segments) + 1e-9))
    columns = arm_columns()
    demos = []
    for i, (start, stop) in enumerate(segments):
        if not 0 <= start < stop <= len(leader.frame_index):
            raise ValueError(
                f"segment {i} [{start}, {stop}) is outside the {len(leader.frame_index)} frames "
                f"of {leader.path}"
            )
        arms = []
        for recording in (leader, follower):
            missing = ~recording.has_skeleton[start:stop]
            if missing.any():
                frame = start + int(np.flatnonzero(missing)[0])
                raise ValueError(
                    f"{recording.path} line {recording.lines[frame]}: segment {i} [{start}, "
                    f"{stop}) has {int(missing.sum())} frames without a skeleton (joint count 0 "
                    f"or every joint at 0, 0, 0), first frame {frame}"
                )
            arms.append(body_frame_arm(recording.real_positions_m(start, stop)))
        demos.append(
            Demonstration(
                leader=arms[0],
                follower=arms[1],
                interaction=interaction,
                split="train" if i < n_train else "test",
                rate_hz=rate_hz,
                source_id=f"{leader.path.stem}-seg{i:02d}",
                leader_columns=columns,
                follower_columns=columns,
            )
        )
    return demos


# --------------------------------------------------------------------------- the datasets
@dataclass
class NuisiDatasetConfig(GlitchFilterKeys, TrajDataConfig):
    """The preprocessed NuiSI file ``root/file``."""

    name: str = "nuisi"
    root: str = "../shared/data/nuisi"
    rate_hz: float = rule(NUISI_RATE_HZ, above=0)


@dataclass
class NuisiRawDatasetConfig(GlitchFilterKeys, DatasetSchema):
    """One raw NuiSI session: two synchronous Nuitrack files and its segments."""

    name: str = "nuisi_raw"
    root: str = "../shared/data/nuisi/raw"
    interaction: str = "rocket_fist_bump"
    leader_file: str = "Rocket_p1.txt"
    follower_file: str = "Rocket_p2.txt"
    segments: list[list[int]] = field(default_factory=lambda: [list(s) for s in ROCKET_SEGMENTS])
    train_fraction: float = fraction(0.8)
    rate_hz: float = rule(NUISI_RATE_HZ, above=0)
    repair_truncated: bool = True


def _glitch_filtered(dataset: Dataset, cfg) -> Dataset:
    if not cfg.filter_glitches:
        return dataset
    from hsmm_study.data.features import filter_dataset_glitches  # numba: loaded when used

    return filter_dataset_glitches(dataset, max_jump=cfg.max_jump)[0]


def _load_npz(cfg: NuisiDatasetConfig) -> Dataset:
    path = cfg.existing_file("NuiSI")
    return _glitch_filtered(read_nuisi_npz(path, cfg.rate_hz, cfg.min_length), cfg)


def _raw_files(cfg: NuisiRawDatasetConfig) -> list[Path]:
    return [Path(cfg.root) / cfg.leader_file, Path(cfg.root) / cfg.follower_file]


def _load_raw(cfg: NuisiRawDatasetConfig) -> Dataset:
    files = _raw_files(cfg)
    for path in files:
        existing_path(path, f"raw Nuitrack files {cfg.leader_file} and {cfg.follower_file}")
    recordings = [read_nuitrack_raw(p, cfg.repair_truncated) for p in files]
    demos = rebuild_segments(*recordings, [tuple(s) for s in cfg.segments], cfg.interaction,
                             cfg.train_fraction, cfg.rate_hz,
                             repair_truncated=cfg.repair_truncated)
    root = str(Path(cfg.root))
    check_min_length(demos, cfg.min_length, root)
    dataset = Dataset("nuisi_raw", tuple(demos), cfg.rate_hz, {"root": root})
    return _glitch_filtered(dataset, cfg)


DATASETS = (
    DatasetEntry(
        "nuisi", NuisiDatasetConfig, _load_npz, NuisiDatasetConfig.input_files,
        "NuiSI human-human recordings (`../shared/data/nuisi/traj_data.npz`, 33 train / 11 "
        "test demonstrations, 29.4 Hz)"),
    DatasetEntry(
        "nuisi_raw", NuisiRawDatasetConfig, _load_raw, _raw_files,
        "NuiSI raw Nuitrack rocket fist bump session (`../shared/data/nuisi/raw`)"),
)
