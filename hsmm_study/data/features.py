"""The reference feature pipeline, one pure function per step.

select joints -> (optional) resample to ``n_steps`` -> positions and velocities ->
concatenate leader and follower into one observation per frame. Velocities are the
difference of consecutive frames with the first frame repeated (so velocity[0] = 0), in
units per frame of the (resampled) sequence (``velocity_units="per_frame"``, the default)
or divided by that sequence's frame interval in seconds (``"per_second"``, from the
demonstration's ``rate_hz``). Also: the per-interaction 80/20 split, a
seeded batch sampler, and an optional filter of tracking glitches.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hsmm_study.data import pepper
from hsmm_study.data.core import INTERACTIONS, VELOCITY_UNITS, Dataset, Demonstration
from hsmm_study.data.retarget import retarget_right_arm

logger = logging.getLogger(__name__)

PEPPER_ANGLES = "pepper_angles"
ARM_JOINTS = ("right_shoulder", "right_elbow", "right_wrist")


# --------------------------------------------------------------------------- selection
def joint_indices(columns: Sequence[str], joints: Sequence[str]) -> np.ndarray:
    """Column indices of ``joints``: ``j_x, j_y, j_z`` when present, else the column ``j``."""
    columns = list(columns)
    if isinstance(joints, str):
        joints = (joints,)
    index = []
    for joint in joints:
        xyz = [f"{joint}_{axis}" for axis in "xyz"]
        if all(name in columns for name in xyz):
            index.extend(columns.index(name) for name in xyz)
        elif joint in columns:
            index.append(columns.index(joint))
        else:
            raise ValueError(
                f"joint {joint!r} not found: expected columns {xyz} or {joint!r}, found {columns}"
            )
    return np.array(index, dtype=int)


def select_joints(
    values: np.ndarray, columns: Sequence[str], joints: Sequence[str]
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The columns of ``joints`` from ``values`` (T, d) and their names."""
    index = joint_indices(columns, joints)
    return np.asarray(values)[:, index], tuple(columns[i] for i in index)


def pepper_angles(demo: Demonstration) -> np.ndarray:
    """The follower's arm retargeted to Pepper's right-arm angles (T, 4)."""
    if demo.follower is None:
        raise ValueError(f"demo {demo.source_id!r} has no follower to retarget to Pepper angles")
    arm, _ = select_joints(demo.follower, demo.follower_columns, ARM_JOINTS)
    return retarget_right_arm(arm)


# --------------------------------------------------------------------------- transforms
def resample(values: np.ndarray, n_steps: int) -> np.ndarray:
    """Linear interpolation of (T, d) onto ``n_steps`` equally spaced times (ends kept)."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or len(values) < 2:
        raise ValueError(f"resample needs (T >= 2, d) values, found shape {values.shape}")
    if n_steps < 2:
        raise ValueError(f"n_steps must be >= 2, found {n_steps}")
    old = np.linspace(0.0, 1.0, len(values))
    new = np.linspace(0.0, 1.0, n_steps)
    return np.column_stack([np.interp(new, old, values[:, j]) for j in range(values.shape[1])])


def velocities(values: np.ndarray) -> np.ndarray:
    """Frame-to-frame differences with the first frame repeated: ``out[0] = 0``."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or len(values) == 0:
        raise ValueError(f"velocities need (T >= 1, d) values, found shape {values.shape}")
    return np.diff(values, axis=0, prepend=values[:1])


def with_velocity(
    values: np.ndarray, columns: Sequence[str], rate_hz: float | None = None
) -> tuple[np.ndarray, tuple[str, ...]]:
    """``[positions, velocities]`` (T, 2d) with velocity columns named ``<name>_vel``:
    velocities per frame, or per second when the frame rate ``rate_hz`` of ``values`` is
    given (the per-frame change times ``rate_hz``)."""
    change = velocities(values)
    if rate_hz is not None:
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number, found {rate_hz!r}")
        change = change * float(rate_hz)
    return np.hstack([values, change]), (*columns, *(f"{name}_vel" for name in columns))


def sequence_rate_hz(n_frames: int, rate_hz: float, n_steps: int | None = None) -> float:
    """Frame rate of a demonstration of ``n_frames`` at ``rate_hz`` after resampling to
    ``n_steps`` frames (None: not resampled): the resampled sequence spans the same
    ``(n_frames - 1) / rate_hz`` seconds in ``n_steps - 1`` intervals."""
    if n_steps is None:
        return float(rate_hz)
    if n_frames < 2:
        raise ValueError(f"resampling needs a demonstration of >= 2 frames, found {n_frames}")
    return float(rate_hz) * (n_steps - 1) / (n_frames - 1)


# --------------------------------------------------------------------------- observations
@dataclass(frozen=True)
class FeatureSpec:
    """Which features :func:`feature_sequences` makes.

    ``follower_joints`` names follower joints, or is ``"pepper_angles"`` (retargeted
    follower arm), or empty for leader-only observations. ``use_velocity`` appends velocities
    to the leader block and, unless ``follower_velocity`` says otherwise, to the follower's;
    ``velocity_units`` is one of :data:`VELOCITY_UNITS`.
    """

    leader_joints: tuple[str, ...] = ("right_wrist",)
    follower_joints: tuple[str, ...] | str = ("right_wrist",)
    use_velocity: bool = True
    n_steps: int | None = None
    follower_velocity: bool | None = None
    velocity_units: str = "per_frame"

    @property
    def follower_uses_velocity(self) -> bool:
        """Whether the follower block gets velocities (``follower_velocity``, else
        ``use_velocity``)."""
        return self.use_velocity if self.follower_velocity is None else self.follower_velocity

    def __post_init__(self) -> None:
        object.__setattr__(self, "leader_joints", _as_tuple(self.leader_joints))
        if self.follower_joints != PEPPER_ANGLES:
            object.__setattr__(self, "follower_joints", _as_tuple(self.follower_joints))
        if not self.leader_joints:
            raise ValueError("FeatureSpec.leader_joints must name at least one joint, found ()")
        if self.n_steps is not None and self.n_steps < 2:
            raise ValueError(f"FeatureSpec.n_steps must be None or >= 2, found {self.n_steps}")
        if self.velocity_units not in VELOCITY_UNITS:
            raise ValueError(f"FeatureSpec.velocity_units must be one of {VELOCITY_UNITS}, "
                             f"found {self.velocity_units!r}")
        object.__setattr__(self, "velocity_units", str(self.velocity_units))


def _as_tuple(joints) -> tuple[str, ...]:
    if joints is None:
        return ()
    if isinstance(joints, str):
        return (joints,)
    return tuple(joints)


class FeatureSequences(NamedTuple):
    """The features of a list of demonstrations: one (T_i, D) array per demonstration, the
    leader/follower dims and the column names (the run-level, split and grouped type is
    :class:`hsmm_study.data.observations.Observations`)."""

    X_list: list[np.ndarray]
    leader_dims: np.ndarray
    follower_dims: np.ndarray
    columns: tuple[str, ...]

    @property
    def lengths(self) -> np.ndarray:
        """T_i per demonstration (for ``fit(np.vstack(X_list), lengths)``)."""
        return np.array([len(x) for x in self.X_list], dtype=int)


def _block(values: np.ndarray, columns: Sequence[str], spec: FeatureSpec, role: str,
           rate_hz: float):
    rate = None
    if spec.velocity_units == "per_second":
        rate = sequence_rate_hz(len(values), rate_hz, spec.n_steps)
    if spec.n_steps is not None:
        values = resample(values, spec.n_steps)
    names = tuple(f"{role}_{name}" for name in columns)
    if spec.follower_uses_velocity if role == "follower" else spec.use_velocity:
        values, names = with_velocity(values, names, rate)
    return values, names


def demo_observation(demo: Demonstration, spec: FeatureSpec) -> tuple[np.ndarray, tuple, int]:
    """One demonstration's observation (T, D), its column names and the leader width."""
    lead, lead_cols = select_joints(demo.leader, demo.leader_columns, spec.leader_joints)
    lead, lead_names = _block(lead, lead_cols, spec, "leader", demo.rate_hz)
    if spec.follower_joints == PEPPER_ANGLES:
        follow, follow_cols = pepper_angles(demo), pepper.RIGHT_ARM_JOINTS
    elif spec.follower_joints:
        if demo.follower is None:
            raise ValueError(
                f"demo {demo.source_id!r} has no follower; FeatureSpec.follower_joints="
                f"{spec.follower_joints} needs one (use () for leader-only observations)"
            )
        follow, follow_cols = select_joints(demo.follower, demo.follower_columns,
                                            spec.follower_joints)  # fmt: skip
    else:
        return lead, lead_names, lead.shape[1]
    follow, follow_names = _block(follow, follow_cols, spec, "follower", demo.rate_hz)
    return np.hstack([lead, follow]), (*lead_names, *follow_names), lead.shape[1]


def feature_sequences(
    demos: Sequence[Demonstration] | Dataset, spec: FeatureSpec = FeatureSpec()
) -> FeatureSequences:
    """Features of ``demos``: leader block (positions[, velocities]), then follower block."""
    demos = list(demos)
    if not demos:
        raise ValueError("feature_sequences needs at least one demonstration, found none")
    X_list, columns, width = [], None, None
    for demo in demos:
        x, names, lead_width = demo_observation(demo, spec)
        if columns is not None and names != columns:
            raise ValueError(
                f"demo {demo.source_id!r} gives columns {names}, the first demo {columns}"
            )
        columns, width = names, lead_width
        X_list.append(x)
    return FeatureSequences(X_list, np.arange(width), np.arange(width, len(columns)),
                            tuple(columns))


# --------------------------------------------------------------------------- splits, batches
def split_per_interaction(
    demos: Sequence[Demonstration] | Dataset,
    train_fraction: float = 0.8,
    random_state: int | np.random.Generator | None = None,
) -> tuple[list[Demonstration], list[Demonstration]]:
    """Per interaction, the first ``floor(train_fraction * n)`` demos train, the rest test.

    With ``random_state`` given, each interaction's demos are shuffled first (seeded).
    The returned demonstrations carry the new ``split``.
    """
    if not 0.0 <= train_fraction <= 1.0:
        raise ValueError(f"train_fraction must be in [0, 1], found {train_fraction}")
    rng = None if random_state is None else np.random.default_rng(random_state)
    groups: dict[str, list[Demonstration]] = {}
    for demo in demos:
        groups.setdefault(demo.interaction, []).append(demo)
    train, test = [], []
    for name in INTERACTIONS:
        group = groups.get(name, [])
        if rng is not None:
            group = [group[i] for i in rng.permutation(len(group))]
        n_train = int(np.floor(train_fraction * len(group) + 1e-9))
        train += [d.replace(split="train") for d in group[:n_train]]
        test += [d.replace(split="test") for d in group[n_train:]]
    return train, test


def sample_batch(
    demos: Sequence[Demonstration] | Dataset,
    k: int = 15,
    random_state: int | np.random.Generator | None = None,
) -> list[Demonstration]:
    """``k`` demonstrations per interaction drawn without replacement (all when fewer, logged).

    Returns the given Demonstration objects themselves, in their input order per interaction.
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, found {k}")
    rng = np.random.default_rng(random_state)
    groups: dict[str, list[Demonstration]] = {}
    for demo in demos:
        groups.setdefault(demo.interaction, []).append(demo)
    batch = []
    for name in INTERACTIONS:
        group = groups.get(name, [])
        if not group:
            continue
        if len(group) <= k:
            if len(group) < k:
                logger.info("%s: %d demonstrations, fewer than k=%d; using all", name,
                            len(group), k)  # fmt: skip
            batch += group
        else:
            chosen = np.sort(rng.choice(len(group), size=k, replace=False))
            batch += [group[i] for i in chosen]
    return batch


# --------------------------------------------------------------------------- glitches
class GlitchFilterResult(NamedTuple):
    """Filtered values and the number of frames replaced."""

    values: np.ndarray
    n_frames: int


def filter_glitches(
    values: np.ndarray,
    columns: Sequence[str],
    joints: Sequence[str] = ("right_wrist",),
    max_jump: float = 0.2,
) -> GlitchFilterResult:
    """Replace tracking glitches of ``joints`` by linear interpolation.

    Walking forward from frame 0 (taken as good), frame t is a glitch when any of the
    joints is more than ``max_jump`` x (t - last good frame) metres from its position at
    the last good frame. The joints' columns at glitch frames are interpolated between the
    neighbouring good frames (held after the last good frame); other columns are kept.
    After filtering no joint moves more than ``max_jump`` between consecutive frames.
    """
    if max_jump <= 0:
        raise ValueError(f"max_jump must be positive, found {max_jump}")
    values = np.array(values, dtype=float)
    index = joint_indices(columns, joints)
    if len(index) % 3:
        raise ValueError(f"glitch filtering needs xyz joints, found columns {index.tolist()}")
    points = values[:, index].reshape(len(values), -1, 3)
    good = np.ones(len(values), dtype=bool)
    last = 0
    for t in range(1, len(values)):
        distance = np.linalg.norm(points[t] - points[last], axis=1).max()
        if distance > max_jump * (t - last):
            good[t] = False
        else:
            last = t
    n_bad = int((~good).sum())
    if n_bad:
        frames = np.arange(len(values))
        for c in index:
            values[~good, c] = np.interp(frames[~good], frames[good], values[good, c])
    return GlitchFilterResult(values, n_bad)


def filter_dataset_glitches(
    dataset: Dataset, joints: Sequence[str] = ("right_wrist",), max_jump: float = 0.2
) -> tuple[Dataset, int]:
    """:func:`filter_glitches` on leader and follower of every demo; logs the frame count."""
    demos, total, touched = [], 0, 0
    for demo in dataset:
        leader = filter_glitches(demo.leader, demo.leader_columns, joints, max_jump)
        changes = {"leader": leader.values}
        count = leader.n_frames
        if demo.follower is not None and _has_joints(demo.follower_columns, joints):
            follower = filter_glitches(demo.follower, demo.follower_columns, joints, max_jump)
            changes["follower"] = follower.values
            count += follower.n_frames
        total += count
        touched += count > 0
        demos.append(demo.replace(**changes) if count else demo)
    logger.info(
        "%s: glitch filter (max_jump=%.3g m) replaced %d frames in %d of %d demonstrations",
        dataset.name,
        max_jump,
        total,
        touched,
        len(dataset),
    )
    return dataset.with_demos(demos), total


def _has_joints(columns: Sequence[str], joints: Sequence[str]) -> bool:
    try:
        joint_indices(columns, joints)
    except ValueError:
        return False
    return True
