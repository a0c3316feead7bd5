"""Trial metrics: hand-to-hand distance and touch in contact, smoothness, limits, lag,
self-collision, compute time.

The hand point of both bodies is the palm centre (Pepper's ``r_palm``, the human's
``HumanPlacement.hand_point``). The contact metrics (:data:`CONTACT_METRICS`) are computed
only for the contact interactions (handshake and both fist bumps; not the hand wave), and
the times to contact or touch only for trials that reached it (they are absent, not
censored, otherwise: read them with ``contact_reached``/``touch_reached``, the reach rate).

Definitions (all per trial):

- contact phase (of the human, controller-independent): the longest run of replayed frames
  in which the human's wrist is at least ``extension_fraction`` of its largest forward
  displacement (body-frame x, from the first frame) out; the moment of contact is its first
  frame.
- ``distance_at_contact``, ``distance_min``, ``distance_mean``: Pepper's palm centre to the
  human's (m) at the moment of contact and over the contact phase.
- ``reach_feasibility``: the fraction of the contact phase's frames at which Pepper's palm
  centre can reach the human's (:func:`hsmm_study.sim.reach.reach_feasibility`; a property
  of the placement and the demonstration, not of the controller; given by the caller).
- ``contact_reached``: 1 if that distance falls to ``contact_distance`` at a control step
  inside the contact phase, else 0; ``time_to_first_contact``: seconds from the start of the
  contact phase (its first control step) until it first does (reached trials only).
- ``touch_reached``: 1 if the human hand's collision sphere touches Pepper's hand links
  (pybullet closest points at distance <= 0) at a step inside the contact phase, else 0;
  ``time_to_first_touch`` the first such time after the phase's start (touched trials only);
  ``touch_fraction`` the fraction of contact-phase steps in touch; ``hand_penetration_max``
  the deepest overlap of the two hands' shapes over the whole trial (m; 0 when they never
  touch): the human hand is not solid, so a large value means Pepper's hand went into it.
- ``contact_reached_whole_trial``, ``time_to_first_contact_whole_trial`` (s from the trial's
  start), ``touch_reached_whole_trial``, ``time_to_first_touch_whole_trial``,
  ``touch_fraction_whole_trial``: the same over every step of the trial (secondary: contact
  before or after the human's contact phase counts here).
- ``self_collision_fraction``: fraction of control steps at which Pepper's right arm touches
  its base, torso or head; ``self_penetration_max``: the deepest such contact (m; 0: none).
- ``limit_violation_fraction``: fraction of control steps whose command has any angle more
  than 1e-9 rad outside Pepper's limits; ``limit_excess_max``: the largest excess (rad).
- ``log_dimensionless_jerk``: ``-ln((T^3 / v_peak^2) * integral |jerk|^2 dt)`` of the executed
  hand path (Balasubramanian et al. 2015's LDLJ; higher is smoother, independent of duration,
  amplitude and sampling rate for a smooth path). The path is the forward kinematics of the
  executed angles after every physics step (a fixed rate, whatever the control rate),
  low-passed at ``jerk_cutoff_hz`` (10 Hz, zero-phase Butterworth) so that the servo's
  step-by-step corrections do not dominate it.
- ``sparc``: the spectral arc length (Balasubramanian et al. 2015's SPARC, :func:`sparc`;
  higher, i.e. closer to 0, is smoother) of the palm centre's speed over the whole trial,
  from the same physics-rate path, not low-passed (SPARC's own adaptive cut-off of at most
  10 Hz and amplitude threshold 0.05 discard the high-frequency part).
- ``command_lag``: the delay (s) in ``[0, max_lag]`` that minimises the mean squared
  difference between executed angles and delayed commands; ``tracking_rmse``: the RMS of
  executed minus commanded angles at that delay (rad).
- ``compute_median_ms``, ``compute_max_ms``: the controller's wall time per step;
  ``compute_frame_median_ms``: its median over the steps at which a new recorded frame
  arrived (where the HSMM controllers run their filter step).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.signal

from hsmm_study.data.pepper import RIGHT_ARM_LIMITS
from hsmm_study.sim.config import CONTACT_INTERACTIONS
from hsmm_study.sim.kinematics import palm_position

logger = logging.getLogger(__name__)

#: Every metric of :func:`trial_metrics`, in its order, with its unit ("1": dimensionless).
METRIC_UNITS = {
    "distance_at_contact": "m",
    "distance_min": "m",
    "distance_mean": "m",
    "time_to_first_contact": "s",
    "contact_reached": "1",
    "time_to_first_touch": "s",
    "touch_reached": "1",
    "touch_fraction": "1",
    "hand_penetration_max": "m",
    "time_to_first_contact_whole_trial": "s",
    "contact_reached_whole_trial": "1",
    "time_to_first_touch_whole_trial": "s",
    "touch_reached_whole_trial": "1",
    "touch_fraction_whole_trial": "1",
    "self_collision_fraction": "1",
    "self_penetration_max": "m",
    "limit_violation_fraction": "1",
    "limit_excess_max": "rad",
    "log_dimensionless_jerk": "1",
    "sparc": "1",
    "command_lag": "s",
    "tracking_rmse": "rad",
    "compute_median_ms": "ms",
    "compute_max_ms": "ms",
    "compute_frame_median_ms": "ms",
}
METRIC_NAMES = tuple(METRIC_UNITS)
#: The metric a trial's caller supplies (a property of the demonstration and placement,
#: :func:`hsmm_study.sim.reach.reach_feasibility`); :func:`trial_metrics` passes it through,
#: after :data:`METRIC_NAMES`, for the contact interactions.
PLACEMENT_METRIC_UNITS = {"reach_feasibility": "1"}
#: The metrics computed only for the contact interactions.
CONTACT_METRICS = (
    "distance_at_contact",
    "distance_min",
    "distance_mean",
    "time_to_first_contact",
    "contact_reached",
    "time_to_first_touch",
    "touch_reached",
    "touch_fraction",
    "hand_penetration_max",
    "time_to_first_contact_whole_trial",
    "contact_reached_whole_trial",
    "time_to_first_touch_whole_trial",
    "touch_reached_whole_trial",
    "touch_fraction_whole_trial",
)
#: The metrics present only for trials that reached contact / touch.
CONDITIONAL_METRICS = {"time_to_first_contact": "contact_reached",
                       "time_to_first_touch": "touch_reached",
                       "time_to_first_contact_whole_trial": "contact_reached_whole_trial",
                       "time_to_first_touch_whole_trial": "touch_reached_whole_trial"}
#: Whether a higher value is better, per metric (for "which controller wins").
HIGHER_IS_BETTER = {"contact_reached": True, "touch_reached": True, "touch_fraction": True,
                    "contact_reached_whole_trial": True, "touch_reached_whole_trial": True,
                    "touch_fraction_whole_trial": True, "reach_feasibility": True,
                    "log_dimensionless_jerk": True, "sparc": True}
#: SPARC's defaults (Balasubramanian et al. 2015): the largest cut-off frequency (Hz), the
#: amplitude threshold of the adaptive cut-off, and the zero-padding level (the speed profile
#: is padded to 2 ** (ceil(log2 n) + SPARC_PADDING) samples).
SPARC_CUTOFF_HZ = 10.0
SPARC_AMPLITUDE_THRESHOLD = 0.05
SPARC_PADDING = 4
#: Low-pass cut-off (Hz) of the executed hand path before its jerk is measured.
JERK_CUTOFF_HZ = 10.0


def contact_phase(wrist_body: np.ndarray, extension_fraction: float = 0.8) -> np.ndarray:
    """Boolean mask (T,) of the human's contact phase (see the module docstring)."""
    wrist_body = np.asarray(wrist_body, dtype=float)
    if wrist_body.ndim != 2 or wrist_body.shape[1] != 3 or len(wrist_body) == 0:
        raise ValueError(f"expected wrist positions of shape (T, 3), found {wrist_body.shape}")
    if not 0.0 < extension_fraction <= 1.0:
        raise ValueError(f"extension_fraction must be in (0, 1], found {extension_fraction}")
    forward = wrist_body[:, 0] - wrist_body[0, 0]
    out = forward >= extension_fraction * forward.max()
    if forward.max() <= 0:
        out = np.zeros(len(forward), dtype=bool)
        out[int(np.argmax(forward))] = True
        return out
    # keep the longest contiguous run
    edges = np.flatnonzero(np.diff(np.concatenate([[0], out.astype(int), [0]])))
    starts, stops = edges[::2], edges[1::2]
    best = int(np.argmax(stops - starts))
    mask = np.zeros(len(forward), dtype=bool)
    mask[starts[best] : stops[best]] = True
    return mask


def low_pass(positions: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass (``filtfilt``) of a path (T, d) along time."""
    positions = np.asarray(positions, dtype=float)
    nyquist = rate_hz / 2.0
    if not 0.0 < cutoff_hz < nyquist:
        raise ValueError(
            f"cutoff_hz must be in (0, {nyquist:g}) (the Nyquist frequency of {rate_hz:g} Hz), "
            f"found {cutoff_hz}"
        )
    b, a = scipy.signal.butter(4, cutoff_hz / nyquist)
    padlen = 3 * max(len(a), len(b))
    if len(positions) <= padlen:
        raise ValueError(f"need more than {padlen} samples to low-pass, found {len(positions)}")
    return scipy.signal.filtfilt(b, a, positions, axis=0)


def log_dimensionless_jerk(
    positions: np.ndarray, rate_hz: float, cutoff_hz: float | None = None
) -> float:
    """LDLJ of a sampled path (T, d) at ``rate_hz`` (see the module docstring), after
    :func:`low_pass` at ``cutoff_hz`` when given; NaN for a path that never moves (peak speed
    0), whose jerk measure is undefined."""
    positions = np.asarray(positions, dtype=float)
    if positions.ndim == 1:
        positions = positions[:, None]
    if len(positions) < 5:
        raise ValueError(f"need at least 5 samples for a jerk measure, found {len(positions)}")
    if cutoff_hz is not None:
        positions = low_pass(positions, rate_hz, cutoff_hz)
    dt = 1.0 / rate_hz
    velocity = np.gradient(positions, dt, axis=0)
    jerk = np.gradient(np.gradient(velocity, dt, axis=0), dt, axis=0)
    duration = (len(positions) - 1) * dt
    peak = np.linalg.norm(velocity, axis=1).max()
    if peak <= 0:
        logger.warning("the path never moves: its jerk measure is undefined (NaN)")
        return float("nan")
    integral = np.trapezoid(np.sum(jerk**2, axis=1), dx=dt)
    return float(-np.log(duration**3 / peak**2 * integral))


def sparc(speed: np.ndarray, rate_hz: float, cutoff_hz: float = SPARC_CUTOFF_HZ,
          amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD,
          padding: int = SPARC_PADDING) -> float:
    """Spectral arc length of a speed profile (T,) sampled at ``rate_hz`` (Balasubramanian
    et al. 2015): the profile's Fourier magnitude spectrum, zero-padded to
    ``2 ** (ceil(log2 T) + padding)`` samples and normalised by its value at 0 Hz, is cut at
    the largest frequency up to ``cutoff_hz`` at which it is still at least
    ``amplitude_threshold``; SPARC is minus the arc length of that curve with the frequency
    axis normalised by the cut-off. Higher (closer to 0) is smoother; independent of the
    profile's amplitude and (nearly) of its duration. NaN for a profile that never moves."""
    speed = np.asarray(speed, dtype=float)
    if speed.ndim != 1 or len(speed) < 2 or not np.isfinite(speed).all():
        raise ValueError(f"speed must be a finite profile (T,) with T >= 2, found shape "
                         f"{speed.shape}")
    if not rate_hz > 0 or not cutoff_hz > 0 or not 0 < amplitude_threshold < 1:
        raise ValueError(f"need rate_hz > 0, cutoff_hz > 0 and amplitude_threshold in (0, 1), "
                         f"found {rate_hz}, {cutoff_hz}, {amplitude_threshold}")
    if int(padding) != padding or padding < 0:
        raise ValueError(f"padding must be an integer >= 0, found {padding!r}")
    n = 2 ** (int(np.ceil(np.log2(len(speed)))) + int(padding))
    magnitude = np.abs(np.fft.rfft(speed, n))
    if magnitude[0] <= 0:
        logger.warning("the speed profile is zero: its SPARC is undefined (NaN)")
        return float("nan")
    frequency = np.fft.rfftfreq(n, 1.0 / rate_hz)
    keep = frequency <= cutoff_hz
    frequency, magnitude = frequency[keep], magnitude[keep] / magnitude[0]
    last = int(np.flatnonzero(magnitude >= amplitude_threshold)[-1])
    if last == 0:
        raise ValueError(f"the spectrum falls below {amplitude_threshold} within one frequency "
                         f"bin ({rate_hz / n:g} Hz): the profile is too short to measure")
    frequency, magnitude = frequency[: last + 1], magnitude[: last + 1]
    steps = np.diff(frequency) / frequency[-1]
    return float(-np.sum(np.sqrt(steps**2 + np.diff(magnitude) ** 2)))


def palm_speed(hand_path: np.ndarray, rate_hz: float) -> np.ndarray:
    """Speed (T,) of a sampled path (T, 3) (central differences)."""
    return np.linalg.norm(np.gradient(np.asarray(hand_path, dtype=float), 1.0 / rate_hz,
                                      axis=0), axis=1)


def command_lag(
    commands: np.ndarray, executed: np.ndarray, rate_hz: float, max_lag: float = 0.5
) -> tuple[float, float]:
    """``(lag seconds, RMS error rad)`` of executed angles behind commands (N, 4) (see above).

    ``executed[k]`` is measured at step k before ``commands[k]`` is sent, so a perfect
    tracker has a lag of one step.
    """
    commands = np.asarray(commands, dtype=float)
    executed = np.asarray(executed, dtype=float)
    if commands.shape != executed.shape or commands.ndim != 2:
        raise ValueError(
            f"commands {commands.shape} and executed {executed.shape} must be equal (N, 4)"
        )
    n = len(commands)
    max_steps = int(min(round(max_lag * rate_hz), n - 2))
    if max_steps < 1:
        raise ValueError(f"need more than 2 steps to measure a lag, found {n}")
    errors = [np.mean((executed[k:] - commands[: n - k]) ** 2) for k in range(1, max_steps + 1)]
    best = int(np.argmin(errors))
    return (best + 1) / rate_hz, float(np.sqrt(errors[best]))


def limit_violations(commands: np.ndarray, atol: float = 1e-9) -> tuple[float, float]:
    """``(fraction of steps with any angle more than atol outside the limits, largest excess
    rad)``; ``atol`` ignores rounding at a limit."""
    commands = np.asarray(commands, dtype=float)
    below = RIGHT_ARM_LIMITS[:, 0] - commands
    above = commands - RIGHT_ARM_LIMITS[:, 1]
    excess = np.maximum(np.maximum(below, above), 0.0)
    return float(np.mean(excess.max(axis=1) > atol)), float(excess.max())


def trial_metrics(
    result,
    contact_distance: float = 0.1,
    extension_fraction: float = 0.8,
    jerk_cutoff_hz: float = JERK_CUTOFF_HZ,
    contact_interactions=CONTACT_INTERACTIONS,
    reach_feasibility: float | None = None,
) -> dict:
    """The metrics of a :class:`~hsmm_study.sim.trial.TrialResult` as ``{name: float}``:
    the contact metrics only for ``contact_interactions``, the times only when reached;
    ``reach_feasibility`` (of the trial's demonstration and placement, computed by the
    caller) is passed through for the contact interactions."""
    if result.executed_physics is None or result.physics_rate_hz is None:
        raise ValueError(
            f"trial of {result.demo_id!r} has no executed angles at the physics rate "
            "(executed_physics, physics_rate_hz); run_trial records them"
        )

    violation_fraction, excess = limit_violations(result.commands)
    lag, rmse = command_lag(result.commands, result.executed, result.control_rate_hz)
    hand_path = palm_position(result.executed_physics)
    compute_ms = 1e3 * np.asarray(result.compute_seconds)
    new_frame = np.diff(result.frames, prepend=-1) != 0
    self_depth = (
        np.full(len(result.times), np.nan)
        if result.self_penetration is None
        else np.asarray(result.self_penetration, dtype=float)
    )
    out = {}
    if result.interaction in tuple(contact_interactions):
        out.update(contact_metrics(result, contact_distance, extension_fraction))
        if reach_feasibility is not None:
            if not 0.0 <= reach_feasibility <= 1.0:
                raise ValueError(f"reach_feasibility must be a fraction in [0, 1], found "
                                 f"{reach_feasibility}")
            out["reach_feasibility"] = float(reach_feasibility)
    out.update({
        "self_collision_fraction": float(np.mean(np.isfinite(self_depth))),
        "self_penetration_max": float(np.nanmax(self_depth, initial=0.0)),
        "limit_violation_fraction": violation_fraction,
        "limit_excess_max": excess,
        "log_dimensionless_jerk": log_dimensionless_jerk(
            hand_path, result.physics_rate_hz, jerk_cutoff_hz
        ),
        "sparc": sparc(palm_speed(hand_path, result.physics_rate_hz), result.physics_rate_hz),
        "command_lag": lag,
        "tracking_rmse": rmse,
        "compute_median_ms": float(np.median(compute_ms)),
        "compute_max_ms": float(compute_ms.max()),
        "compute_frame_median_ms": float(np.median(compute_ms[new_frame])),
    })
    return {name: out[name] for name in (*METRIC_NAMES, *PLACEMENT_METRIC_UNITS) if name in out}


def contact_metrics(result, contact_distance: float = 0.1, extension_fraction: float = 0.8
                    ) -> dict:
    """The contact metrics (:data:`CONTACT_METRICS`) of one trial (see the module docstring)."""
    if not contact_distance > 0:
        raise ValueError(f"contact_distance must be > 0 m, found {contact_distance}")
    distance = np.linalg.norm(result.robot_hand - result.human_hand, axis=1)
    replayed = result.human_wrist_body[: int(result.frames.max()) + 1]
    phase_frames = contact_phase(replayed, extension_fraction)
    in_phase = phase_frames[result.frames]
    if not in_phase.any():
        raise ValueError(
            f"trial of {result.demo_id!r}: no control step falls in the contact phase "
            f"(frames {np.flatnonzero(phase_frames)[[0, -1]].tolist()})"
        )
    near = distance <= contact_distance
    depth = (
        np.full(len(distance), np.nan)
        if result.hand_penetration is None
        else np.asarray(result.hand_penetration, dtype=float)
    )
    touching = np.isfinite(depth)
    times = np.asarray(result.times, dtype=float)
    phase_start = times[np.argmax(in_phase)]
    out = {
        "distance_at_contact": float(distance[np.argmax(in_phase)]),
        "distance_min": float(distance[in_phase].min()),
        "distance_mean": float(distance[in_phase].mean()),
        "contact_reached": float((near & in_phase).any()),
        "touch_reached": float((touching & in_phase).any()),
        "touch_fraction": float(touching[in_phase].mean()),
        "hand_penetration_max": float(np.nanmax(depth, initial=0.0)),
        "contact_reached_whole_trial": float(near.any()),
        "touch_reached_whole_trial": float(touching.any()),
        "touch_fraction_whole_trial": float(touching.mean()),
    }
    for name, hits in (("contact", near), ("touch", touching)):
        inside = np.flatnonzero(hits & in_phase)
        if inside.size:
            out[f"time_to_first_{name}"] = float(times[inside[0]] - phase_start)
        if hits.any():
            out[f"time_to_first_{name}_whole_trial"] = float(times[np.argmax(hits)])
    return out
