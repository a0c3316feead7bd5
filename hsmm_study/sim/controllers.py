"""Controllers of Pepper's right arm: hard-coded controller, HSMM, and HSMM + IK.

Every controller has the same small interface (:class:`Controller`): ``reset(initial_angles)``
before a trial, then ``command(observation, t)`` once per control step, returning the four
right-arm angles (radians, :data:`~hsmm_study.data.pepper.RIGHT_ARM_JOINTS` order). Commands
are returned unclipped, so that the trial can count joint-limit violations.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hsmm_study.data.pepper import REST_POSE
from hsmm_study.interaction.prediction import StreamingPredictor, StreamingState
from hsmm_study.sim.ik import solve_ik
from hsmm_study.sim.kinematics import forward_kinematics, hand_and_jacobian, palm_position
from hsmm_study.sim.scene import HumanPlacement

logger = logging.getLogger(__name__)

#: Slices of the wrist position in a NuiSI-style leader frame (shoulder, elbow, wrist xyz).
SHOULDER, ELBOW, WRIST = slice(0, 3), slice(3, 6), slice(6, 9)


@dataclass(frozen=True)
class Observation:
    """What a controller sees at one control step.

    ``leader_frame`` is the human as the tracker saw it in recorded frame ``frame`` (body
    frame, shoulder, elbow, wrist xyz; with the trial's :class:`~hsmm_study.sim.trial.
    Sensing` latency an older frame than the one shown, possibly noisy, and moved by the
    responsive human model), ``human_hand`` its palm centre (world); it reached the
    controller at ``frame_time`` seconds (the recorded time of the frame shown);
    ``new_frame`` is True when it differs from the previous step's frame (the recording
    advances at its own rate, slower than fast control loops). World-frame positions are in
    the robot's world.
    """

    t: float
    frame: int
    new_frame: bool
    leader_frame: np.ndarray
    human_hand: np.ndarray
    robot_angles: np.ndarray
    frame_time: float | None = None


class Controller(Protocol):
    name: str

    def reset(self, initial_angles: np.ndarray) -> None: ...

    def command(self, observation: Observation, t: float) -> np.ndarray: ...


# -- hard-coded controller ------------------------------------------------------------------

#: The source's hard-coded goals (degrees): rest, reach, shake-up and fist-bump-up poses.
HARD_CODED_POSES_DEG = {
    "rest": (90.0, -1.0, 90.0, 1.0),
    "reach": (51.0, -1.0, 74.0, 52.0),
    "shake": (31.0, -1.0, 74.0, 52.0),
    "bump": (-35.0, -1.0, 74.0, 19.0),
    # the wave is not in the source's hard-coded controller: the raised arm swings sideways
    # (shoulder roll)
    "wave_out": (-30.0, -60.0, 90.0, 60.0),
    "wave_in": (-30.0, -20.0, 90.0, 60.0),
}
#: The source blended ``q <- 0.3 q + 0.7 goal`` once per frame at 30 Hz.
SOURCE_BLEND_RETENTION = 0.3
SOURCE_CONTROL_RATE_HZ = 30.0
#: The source switched shake poses every 8 control frames at 30 Hz.
SOURCE_SHAKE_HALF_PERIOD_S = 8.0 / SOURCE_CONTROL_RATE_HZ


@dataclass(frozen=True)
class HardCodedTiming:
    """The hard-coded controller's schedule, in seconds after its start."""

    reach_s: float = 1.0
    shake_half_period_s: float = SOURCE_SHAKE_HALF_PERIOD_S
    n_shakes: int = 3
    bump_s: float = 1.5
    wave_half_period_s: float = 0.4
    n_waves: int = 3
    hold_s: float = 0.5

    def __post_init__(self):
        for name in ("reach_s", "shake_half_period_s", "bump_s", "wave_half_period_s", "hold_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"HardCodedTiming.{name} must be >= 0, "
                                 f"found {getattr(self, name)}")
        for name in ("n_shakes", "n_waves"):
            if getattr(self, name) < 0:
                raise ValueError(f"HardCodedTiming.{name} must be >= 0, "
                                 f"found {getattr(self, name)}")


def _oscillation(base: str, swing: str, start_s: float, half_period_s: float, n: int):
    """``[(0, base), (start_s, swing), (start_s + half, base), ...]``: ``n`` swings and back,
    with the time at which the last one ends."""
    steps = [(0.0, base)]
    for k in range(n):
        t = start_s + 2 * k * half_period_s
        steps += [(t, swing), (t + half_period_s, base)]
    return steps, start_s + 2 * n * half_period_s


def hard_coded_schedule(interaction: str, timing: HardCodedTiming = HardCodedTiming()):
    """Goal changes ``[(seconds after start, goal angles (4,)), ...]`` of the hard-coded controller.

    Handshake: reach, then alternate shake/reach ``n_shakes`` times, hold, rest. Both fist
    bumps: reach, then bump, rest. Hand wave (not in the source): raise the arm, swing it
    ``n_waves`` times, rest. Before the start the goal is the rest pose.
    """
    pose = {name: np.deg2rad(value) for name, value in HARD_CODED_POSES_DEG.items()}
    if interaction == "handshake":
        steps, end = _oscillation(
            "reach", "shake", timing.reach_s, timing.shake_half_period_s, timing.n_shakes
        )
        steps.append((end + timing.hold_s, "rest"))
    elif interaction in ("rocket_fist_bump", "parachute_fist_bump"):
        steps = [
            (0.0, "reach"),
            (timing.reach_s, "bump"),
            (timing.reach_s + timing.bump_s, "rest"),
        ]
    elif interaction == "hand_wave":
        steps, end = _oscillation(
            "wave_in", "wave_out", timing.reach_s, timing.wave_half_period_s, timing.n_waves
        )
        steps.append((end + timing.hold_s, "rest"))
    else:
        raise ValueError(
            f"no hard-coded controller for interaction {interaction!r}; expected hand_wave, "
            "handshake, rocket_fist_bump or parachute_fist_bump"
        )
    return [(time, pose[name]) for time, name in steps]


class HardCodedController:
    """The source's hard-coded controller, with its timing in seconds.

    The goal is piecewise constant (:func:`hard_coded_schedule`); the command follows it as the
    continuous first-order lag whose samples at 30 Hz are the source's per-frame blend
    ``q <- 0.3 q + 0.7 goal`` (time constant ``(1/30) / ln(1/0.3)`` = 27.7 ms). The command is
    evaluated in closed form at the step time, so it is the same at any control rate. The
    human only matters through the start: the recorded time of the first frame in which the
    human's hand has moved more than ``start_displacement`` metres from where it was at the
    first step (``None``: start at ``t = 0``).
    """

    def __init__(
        self,
        interaction: str,
        timing: HardCodedTiming = HardCodedTiming(),
        start_displacement: float | None = 0.05,
        name: str = "hard_coded",
    ):
        self.schedule = hard_coded_schedule(interaction, timing)
        if start_displacement is not None and not start_displacement >= 0:
            raise ValueError(f"start_displacement must be >= 0 or None, found {start_displacement}")
        self.interaction = interaction
        self.start_displacement = start_displacement
        self.name = name
        self.time_constant = (1.0 / SOURCE_CONTROL_RATE_HZ) / np.log(1.0 / SOURCE_BLEND_RETENTION)
        self.reset(REST_POSE)

    def reset(self, initial_angles) -> None:
        self._initial = np.array(initial_angles, dtype=float)
        self._start: float | None = 0.0 if self.start_displacement is None else None
        self._first_hand: np.ndarray | None = None

    @property
    def start_time(self) -> float | None:
        """When the schedule started (seconds into the trial), or None before it did."""
        return self._start

    def command_at(self, t: float) -> np.ndarray:
        """The command at trial time ``t`` (closed form, independent of the control rate)."""
        if self._start is None or t < self._start:
            return self._lag(self._initial, REST_POSE, t)
        q = self._lag(self._initial, REST_POSE, self._start)
        elapsed = t - self._start
        times = [time for time, _ in self.schedule] + [np.inf]
        for (t0, goal), t1 in zip(self.schedule, times[1:], strict=True):
            if elapsed < t1:
                return self._lag(q, goal, elapsed - t0)
            q = self._lag(q, goal, t1 - t0)
        return q

    def _lag(self, q0: np.ndarray, goal: np.ndarray, dt: float) -> np.ndarray:
        return goal + (q0 - goal) * np.exp(-max(dt, 0.0) / self.time_constant)

    def command(self, observation: Observation, t: float) -> np.ndarray:
        if self._start is None:
            hand = np.asarray(observation.human_hand, dtype=float)
            if self._first_hand is None:
                self._first_hand = hand
            if np.linalg.norm(hand - self._first_hand) > self.start_displacement:
                # the recorded time of the frame, so the start is the same at any control rate
                self._start = float(t if observation.frame_time is None else observation.frame_time)
                logger.debug("hard-coded controller %s started at t=%.3f s", self.interaction, t)
        return self.command_at(t)


# -- HSMM ---------------------------------------------------------------------------------


class HSMMController:
    """Pepper's angles predicted online by GMR on an HSMM (or HMM) of human + Pepper.

    The model's leader dims are :func:`hsmm_study.sim.training.leader_features` of the human
    (wrist position and per-frame difference, body frame), its follower dims Pepper's four
    angles (retargeted follower data). The filter is stepped once per new recorded frame, so
    the model's durations keep their meaning at any control rate. With ``smoothing_s > 0``
    the command is a first-order low-pass of the prediction with that time constant (exact
    discretisation ``q <- q + (1 - exp(-dt / smoothing_s)) (prediction - q)``, dt the
    control period).
    """

    def __init__(
        self,
        params,
        leader_dims=range(6),
        follower_dims=range(6, 10),
        smoothing_s: float = 0.0,
        name: str = "hsmm",
    ):
        if not smoothing_s >= 0:
            raise ValueError(f"smoothing_s must be >= 0, found {smoothing_s}")
        self.predictor = StreamingPredictor(params, list(leader_dims), list(follower_dims))
        if self.predictor.follower_dims.size != 4:
            raise ValueError(
                f"follower_dims must name Pepper's 4 right-arm angles, found "
                f"{self.predictor.follower_dims.tolist()}"
            )
        if self.predictor.leader_dims.size != 6:
            raise ValueError(
                f"leader_dims must name the 6 wrist features of training.leader_features, found "
                f"{self.predictor.leader_dims.tolist()}"
            )
        self.params = params
        self.smoothing_s = float(smoothing_s)
        self.name = name
        # compile (or load) the filter kernels now, so that no control step pays for it
        self.predictor.step(self.predictor.reset(), np.array(self.predictor.leader_model.means[0]))
        self.reset(REST_POSE)

    def reset(self, initial_angles) -> None:
        self.state: StreamingState = self.predictor.reset()
        self.prediction = np.array(initial_angles, dtype=float)
        self._output = self.prediction.copy()
        self._previous_wrist: np.ndarray | None = None
        self._last_t: float | None = None

    @property
    def state_probs(self) -> np.ndarray:
        """p(state | human so far), (K,)."""
        return self.state.state_probs

    def command(self, observation: Observation, t: float) -> np.ndarray:
        if observation.new_frame or self._previous_wrist is None:
            wrist = np.asarray(observation.leader_frame, dtype=float)[WRIST]
            previous = wrist if self._previous_wrist is None else self._previous_wrist
            row = np.concatenate([wrist, wrist - previous])
            self.state, mean, _ = self.predictor.step(self.state, row)
            self.prediction = mean
            self._previous_wrist = wrist
        if self.smoothing_s > 0 and self._last_t is not None:
            alpha = 1.0 - np.exp(-(t - self._last_t) / self.smoothing_s)
            self._output = self._output + alpha * (self.prediction - self._output)
        else:
            self._output = self.prediction.copy()
        self._last_t = t
        return self._output.copy()


def state_hand_distances(
    params, placement: HumanPlacement, wrist_dims=range(3), follower_dims=range(6, 10)
) -> np.ndarray:
    """Per state, the distance (m) between Pepper's palm centre at the state's mean angles and the
    human's wrist at the state's mean (placed in the world by ``placement``)."""
    means = np.asarray(params.means)
    human = placement.to_world(means[:, list(wrist_dims)])
    robot = palm_position(means[:, list(follower_dims)])
    return np.linalg.norm(robot - human, axis=1)


def contact_states(params, placement: HumanPlacement, margin: float = 0.1, **dims) -> np.ndarray:
    """The model's contact states: those whose predicted hands come within ``margin`` (m) of
    the model's closest approach (:func:`state_hand_distances`)."""
    if not margin >= 0:
        raise ValueError(f"margin must be >= 0, found {margin}")
    distance = state_hand_distances(params, placement, **dims)
    return np.flatnonzero(distance <= distance.min() + margin)


class HSMMIKController:
    """HSMM posture, adapted by IK to reach the human's hand during contact states.

    Per step: ``q_h`` from :class:`HSMMController`; ``w`` = the filter's probability of the
    contact states. In contact (``w >= min_contact_weight``) the regularised IK
    (:func:`~hsmm_study.sim.ik.solve_ik`) solves for Pepper's palm centre at the target,
    starting from and regularised towards ``q_h``, and the command is
    ``q_h + w (q_ik - q_h)``. Outside contact it is ``q_h`` exactly (no IK is solved).

    The target is the human's palm centre moved ``standoff`` metres towards Pepper's palm
    centre at ``q_h`` (at most to it): with ``standoff`` about the sum of the two hands'
    radii the hands meet instead of passing through each other; 0 aims at the human's palm
    centre itself.
    """

    def __init__(
        self,
        hsmm: HSMMController,
        contact: np.ndarray,
        damping: float = 0.02,
        posture_weight: float = 1e-4,
        n_iter: int = 20,
        name: str = "hsmm_ik",
        min_contact_weight: float = 0.05,
        standoff: float = 0.0,
    ):
        if not (np.isfinite(standoff) and standoff >= 0):
            raise ValueError(f"standoff must be >= 0 m, found {standoff}")
        self.standoff = float(standoff)
        if not 0.0 < min_contact_weight <= 1.0:
            raise ValueError(f"min_contact_weight must be in (0, 1], found {min_contact_weight}")
        self.min_contact_weight = float(min_contact_weight)
        contact = np.asarray(contact, dtype=int).ravel()
        n_states = hsmm.params.n_states
        if contact.size and (contact.min() < 0 or contact.max() >= n_states):
            raise ValueError(f"contact states {contact.tolist()} out of range 0..{n_states - 1}")
        if contact.size == 0:
            logger.info("HSMM+IK controller %r has no contact states: it equals the HSMM", name)
        self.hsmm = hsmm
        self.contact = contact
        self.name = name
        self.contact_weight = 0.0
        #: The keyword arguments of every :func:`~hsmm_study.sim.ik.solve_ik` call.
        self.ik_options = {"damping": damping, "posture_weight": posture_weight,
                           "n_iter": n_iter}
        # compile (or load) the IK kernel now, so that no control step pays for it
        solve_ik(forward_kinematics(REST_POSE), REST_POSE, **self.ik_options)

    def reset(self, initial_angles) -> None:
        self.hsmm.reset(initial_angles)
        self.contact_weight = 0.0

    def command(self, observation: Observation, t: float) -> np.ndarray:
        q_h = self.hsmm.command(observation, t)
        self.contact_weight = (
            float(self.hsmm.state_probs[self.contact].sum()) if self.contact.size else 0.0
        )
        if self.contact_weight < self.min_contact_weight:
            return q_h
        target = np.asarray(observation.human_hand, dtype=float)
        if self.standoff > 0:
            palm, _ = hand_and_jacobian(q_h, point="palm")
            gap = palm - target
            length = float(np.linalg.norm(gap))
            if length > 1e-9:
                target = target + min(self.standoff, length) / length * gap
        solution = solve_ik(target, q_ref=q_h, **self.ik_options)
        return q_h + self.contact_weight * (solution.angles - q_h)
