"""Seeded synthetic leader/follower demonstrations of the four interactions (the default data).

Each demonstration is built in joint-angle space of a two-segment arm
(:func:`hsmm_study.data.retarget.two_segment_arm_positions`, so that arm segment lengths stay
constant) and turned into
shoulder, elbow and wrist positions in a NuiSI-like body frame (x forward, y left, z up,
metres, origin near the right collar). A demonstration is a chain of phases: rest, reach,
the interaction's own phases, return, rest. The first rest lasts ``rest_seconds`` (0.1 s by
default: like NuiSI's segments, which start at the motion's onset, a demonstration starts
moving within its first few frames). Per demonstration the phase durations,
oscillation amplitude and cycle count and the body size vary; the follower performs the
same interaction a few frames behind the leader with its own body and variation; Gaussian
measurement noise is added to every position. ``segments`` holds the leader's phase index
per frame (names in :data:`SEGMENT_NAMES`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from hsmm_study.config_rules import fraction, rule
from hsmm_study.data.core import (
    INTERACTIONS,
    Dataset,
    Demonstration,
    arm_columns,
    check_min_length,
    normalise_interaction,
)
from hsmm_study.data.registry import DatasetEntry, DatasetSchema

logger = logging.getLogger(__name__)

_REST = (1.50, -0.12, 1.45, 0.35)
_WAVE = (0.60, -0.50, 1.57, 1.30)
# Contact poses keep the shoulder roll just inside Pepper's range (roll <= 0), which puts
# the hand about 0.15 m right of the collar; NuiSI's hands meet nearer the centre line.
_SHAKE = (0.80, -0.06, 1.57, 0.75)
_BUMP_LOW = (0.95, -0.06, 1.57, 0.80)
_UP = (-0.30, -0.06, 1.57, 0.40)
_BUMP_HIGH = (-0.10, -0.10, 1.57, 1.00)
_DOWN = (1.00, -0.15, 1.57, 0.60)


@dataclass(frozen=True)
class _Phase:
    name: str
    seconds: float
    target: tuple[float, float, float, float]
    joint: int | None = None  # index of the oscillating angle
    amplitude: float = 0.0
    cycles: tuple[int, ...] = (0,)


def _plan(reach_seconds: float, contact: tuple, *own: _Phase,
          retract_seconds: float) -> tuple[_Phase, ...]:
    """Rest, reach the ``contact`` pose, the interaction's ``own`` phases, retract, rest."""
    return (_Phase("rest", 0.8, _REST), _Phase("reach", reach_seconds, contact), *own,
            _Phase("retract", retract_seconds, _REST), _Phase("rest_end", 0.6, _REST))


_PLANS: dict[str, tuple[_Phase, ...]] = {
    "hand_wave": _plan(
        0.9, _WAVE, _Phase("wave", 0.7, _WAVE, joint=2, amplitude=0.5, cycles=(3, 4)),
        retract_seconds=0.9),
    "handshake": _plan(
        0.9, _SHAKE, _Phase("shake", 0.5, _SHAKE, joint=0, amplitude=0.15, cycles=(3, 4)),
        retract_seconds=0.9),
    "rocket_fist_bump": _plan(
        0.9, _BUMP_LOW, _Phase("bump", 0.4, _BUMP_LOW), _Phase("up_together", 1.0, _UP),
        retract_seconds=1.1),
    "parachute_fist_bump": _plan(
        1.0, _BUMP_HIGH, _Phase("bump", 0.4, _BUMP_HIGH),
        _Phase("down_oscillating", 0.6, _DOWN, joint=1, amplitude=0.25, cycles=(2, 3)),
        retract_seconds=0.8),
}

#: Names of the ground-truth segments per interaction, indexed by ``Demonstration.segments``.
SEGMENT_NAMES = {name: tuple(p.name for p in plan) for name, plan in _PLANS.items()}


def _smoothstep(tau: np.ndarray) -> np.ndarray:
    return 0.5 - 0.5 * np.cos(np.pi * tau)


def _angle_trajectory(
    plan: tuple[_Phase, ...], rate_hz: float, rng: np.random.Generator, rest_seconds: float
) -> tuple[np.ndarray, np.ndarray]:
    """Angles (T, 4) and phase index (T,) of one demonstration."""
    time_scale = rng.uniform(0.85, 1.2)
    amplitude_scale = rng.uniform(0.75, 1.25)
    pieces, labels = [], []
    pose = np.array(plan[0].target) + rng.normal(0.0, 0.03, 4)
    for index, phase in enumerate(plan):
        target = np.array(phase.target) + rng.normal(0.0, 0.05, 4)
        nominal = rest_seconds if index == 0 else phase.seconds
        if phase.joint is not None:
            cycles = int(rng.choice(phase.cycles))
            seconds = nominal * cycles * time_scale * rng.uniform(0.9, 1.1)
        else:
            cycles = 0
            seconds = nominal * time_scale * rng.uniform(0.85, 1.15)
        n = max(2, int(round(seconds * rate_hz)))
        tau = (np.arange(1, n + 1) / n)[:, None]
        angles = pose + (target - pose) * _smoothstep(tau)
        if phase.joint is not None:
            window = np.minimum(1.0, np.minimum(tau, 1.0 - tau + 1.0 / n) * 6.0)[:, 0]
            swing = phase.amplitude * amplitude_scale * np.sin(2 * np.pi * cycles * tau[:, 0])
            angles[:, phase.joint] += swing * window
        pieces.append(angles)
        labels.append(np.full(n, index))
        pose = target
    return np.vstack(pieces), np.concatenate(labels)


def _body(rng: np.random.Generator) -> dict[str, float | np.ndarray]:
    size = rng.uniform(0.9, 1.1)
    shoulder = np.array([0.0, -0.17 * size, 0.0]) + rng.normal(0.0, 0.01, 3)
    return {"upper": 0.29 * size, "fore": 0.27 * size, "shoulder": shoulder}


def _positions(angles: np.ndarray, body: dict, noise_std: float, rng: np.random.Generator):
    # retarget loads numba and pandas: imported when data is generated, so that this
    # module (the dataset's schema and entry) stays light for the console script
    from hsmm_study.data.retarget import two_segment_arm_positions

    clean = two_segment_arm_positions(angles, body["upper"], body["fore"], body["shoulder"])
    return clean + rng.normal(0.0, noise_std, clean.shape) if noise_std > 0 else clean


def synthetic_demo(
    interaction: str,
    rate_hz: float = 30.0,
    noise_std: float = 0.005,
    max_lag_frames: int = 5,
    random_state: int | np.random.Generator | None = None,
    source_id: str = "synthetic",
    split: str | None = None,
    rest_seconds: float = 0.1,
) -> Demonstration:
    """One synthetic demonstration of ``interaction`` (a canonical name) that rests for
    about ``rest_seconds`` before it moves."""
    if interaction not in _PLANS:
        raise ValueError(f"unknown interaction {interaction!r}: expected one of {INTERACTIONS}")
    if noise_std < 0:
        raise ValueError(f"noise_std must be >= 0, found {noise_std}")
    if max_lag_frames < 0:
        raise ValueError(f"max_lag_frames must be >= 0, found {max_lag_frames}")
    if not rest_seconds >= 0:
        raise ValueError(f"rest_seconds must be >= 0, found {rest_seconds}")
    rng = np.random.default_rng(random_state)
    plan = _PLANS[interaction]
    leader_angles, segments = _angle_trajectory(plan, rate_hz, rng, rest_seconds)
    follower_angles, _ = _angle_trajectory(plan, rate_hz, rng, rest_seconds)
    n_frames = len(leader_angles)
    lag = int(rng.integers(1, max_lag_frames + 1)) if max_lag_frames else 0
    # The follower's own timing, stretched to the leader's length and delayed by ``lag``.
    source_t = np.clip((np.arange(n_frames) - lag) / max(n_frames - 1, 1), 0.0, 1.0)
    grid = np.linspace(0.0, 1.0, len(follower_angles))
    follower_angles = np.column_stack(
        [np.interp(source_t, grid, follower_angles[:, j]) for j in range(4)]
    )
    leader = _positions(leader_angles, _body(rng), noise_std, rng)
    follower = _positions(follower_angles, _body(rng), noise_std, rng)
    columns = arm_columns()
    return Demonstration(
        leader=leader,
        follower=follower,
        interaction=interaction,
        split=split,
        rate_hz=rate_hz,
        source_id=source_id,
        leader_columns=columns,
        follower_columns=columns,
        segments=segments,
    )


def generate_synthetic(
    n_demos_per_interaction: int = 24,
    interactions: tuple[str, ...] | list[str] = INTERACTIONS,
    rate_hz: float = 30.0,
    noise_std: float = 0.005,
    max_lag_frames: int = 5,
    train_fraction: float = 0.8,
    random_state: int | np.random.Generator | None = 0,
    rest_seconds: float = 0.1,
) -> Dataset:
    """A synthetic dataset; per interaction the first ``train_fraction`` demos are "train".

    Each interaction draws from its own child generator, so choosing a subset of
    interactions leaves the demonstrations of the others unchanged.
    """
    if n_demos_per_interaction < 1:
        raise ValueError(f"n_demos_per_interaction must be >= 1, found {n_demos_per_interaction}")
    if not 0.0 <= train_fraction <= 1.0:
        raise ValueError(f"train_fraction must be in [0, 1], found {train_fraction}")
    names = [normalise_interaction(name) for name in interactions]
    children = np.random.default_rng(random_state).spawn(len(INTERACTIONS))
    demos = []
    for name in names:
        rng = children[INTERACTIONS.index(name)]
        n_train = int(np.floor(train_fraction * n_demos_per_interaction + 1e-9))
        for i in range(n_demos_per_interaction):
            demos.append(
                synthetic_demo(
                    name,
                    rate_hz=rate_hz,
                    noise_std=noise_std,
                    max_lag_frames=max_lag_frames,
                    random_state=rng,
                    source_id=f"synthetic-{name}-{i:03d}",
                    split="train" if i < n_train else "test",
                    rest_seconds=rest_seconds,
                )
            )
    logger.info("generated %d synthetic demonstrations of %s", len(demos), names)
    return Dataset(
        "synthetic",
        tuple(demos),
        rate_hz,
        {"segment_names": {name: SEGMENT_NAMES[name] for name in names}},
    )


# --------------------------------------------------------------------------- the dataset
@dataclass
class SyntheticDatasetConfig(DatasetSchema):
    """The built-in synthetic interactions (:func:`generate_synthetic`)."""

    name: str = "synthetic"
    n_demos_per_interaction: int = rule(24, at_least=1)
    interactions: list[str] = field(default_factory=lambda: list(INTERACTIONS))
    rate_hz: float = rule(30.0, above=0)
    noise_std: float = rule(0.005, at_least=0)
    max_lag_frames: int = rule(5, at_least=0)
    train_fraction: float = fraction(0.8)
    seed: int = rule(0, at_least=0)
    # seconds at rest before the motion starts (NuiSI's segments start at its onset)
    rest_seconds: float = 0.1


def _load(cfg: SyntheticDatasetConfig) -> Dataset:
    dataset = generate_synthetic(
        n_demos_per_interaction=cfg.n_demos_per_interaction,
        interactions=tuple(cfg.interactions), rate_hz=cfg.rate_hz, noise_std=cfg.noise_std,
        max_lag_frames=cfg.max_lag_frames, train_fraction=cfg.train_fraction,
        random_state=cfg.seed, rest_seconds=cfg.rest_seconds)
    check_min_length(dataset, cfg.min_length, "synthetic dataset")
    return dataset


DATASETS = (
    DatasetEntry("synthetic", SyntheticDatasetConfig, _load,
                 description="built-in synthetic interactions (`hsmm_study.data.synthetic`), "
                             "generated, not recorded"),
)
