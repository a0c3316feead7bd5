"""One simulated trial: a recorded human replayed in front of Pepper, one controller.

The human's frames advance at the demonstration's recorded rate (frame ``floor(t * rate)``
is shown at time t); the controller is called at ``control_rate_hz``; its command, clipped
to Pepper's limits, is the position-control target of the right-arm joints; the physics
steps at the fixed ``physics_rate_hz`` (a control step runs every physics step whose time
has reached it, so the two rates need not divide each other).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from hsmm_study.data.core import Demonstration
from hsmm_study.data.pepper import REST_POSE, clip_to_limits
from hsmm_study.sim.controllers import ELBOW, SHOULDER, WRIST, Controller, Observation
from hsmm_study.sim.scene import HumanPlacement, PepperScene

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrialSettings:
    """Rates (Hz), the human's placement, and an optional cut-off of the replay (s)."""

    control_rate_hz: float = 100.0
    physics_rate_hz: float = 240.0
    placement: HumanPlacement = field(default_factory=HumanPlacement)
    max_seconds: float | None = None

    def __post_init__(self):
        for name in ("control_rate_hz", "physics_rate_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TrialSettings.{name} must be > 0, found {getattr(self, name)}")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise ValueError(
                f"TrialSettings.max_seconds must be > 0 or None, found {self.max_seconds}"
            )


@dataclass(frozen=True, eq=False)
class TrialResult:
    """Time series of one trial, one row per control step."""

    demo_id: str
    interaction: str
    controller: str
    control_rate_hz: float
    times: np.ndarray  # (N,) s
    frames: np.ndarray  # (N,) recorded frame shown
    commands: np.ndarray  # (N, 4) unclipped commands
    executed: np.ndarray  # (N, 4) measured before the command of the step
    robot_hand: np.ndarray  # (N, 3) world, Pepper's palm centre (the scene's hand link)
    human_hand: np.ndarray  # (N, 3) world, the human's palm centre
    human_wrist_body: np.ndarray  # (T, 3) the recording's wrist, body frame, every frame
    compute_seconds: np.ndarray  # (N,)
    images: tuple[np.ndarray, ...] = ()
    image_times: tuple[float, ...] = ()
    physics_rate_hz: float | None = None
    # (M, 4) executed angles at t = 0 and after every physics step (the motion at a fixed rate)
    executed_physics: np.ndarray | None = None
    # (N,) depth (m) of the human hand's collision sphere in Pepper's hand; NaN: no touch
    hand_penetration: np.ndarray | None = None
    # (N,) deepest contact (m) of Pepper's arm with its body after the last physics step;
    # NaN: none
    self_penetration: np.ndarray | None = None


def _arm_lengths(leader: np.ndarray) -> tuple[float, float]:
    upper = np.linalg.norm(leader[:, ELBOW] - leader[:, SHOULDER], axis=1)
    fore = np.linalg.norm(leader[:, WRIST] - leader[:, ELBOW], axis=1)
    return float(np.median(upper)), float(np.median(fore))


def control_times(demo: Demonstration, settings: TrialSettings) -> np.ndarray:
    """Times (s) of a trial's control steps: every ``1 / control_rate_hz`` over the
    recording (cut at ``max_seconds``); ``ValueError`` for fewer than 5 steps."""
    duration = demo.n_frames / demo.rate_hz
    if settings.max_seconds is not None:
        duration = min(duration, settings.max_seconds)
    n_steps = int(np.floor(duration * settings.control_rate_hz + 1e-9))
    if n_steps < 5:
        raise ValueError(
            f"demo {demo.source_id!r}: {duration:.3f} s gives {n_steps} control steps; need >= 5"
        )
    return np.arange(n_steps) / settings.control_rate_hz


def run_trial(
    demo: Demonstration,
    controller: Controller,
    settings: TrialSettings = TrialSettings(),
    scene: PepperScene | None = None,
    image_times=(),
    render_kwargs: dict | None = None,
) -> TrialResult:
    """Replay ``demo``'s leader (shoulder, elbow, wrist xyz) against ``controller``.

    Pass a ``scene`` to reuse one pybullet world across trials (it is reset here); otherwise
    a headless one is made and closed. ``image_times`` (s) are rendered offscreen.
    """
    leader = np.asarray(demo.leader, dtype=float)
    if leader.shape[1] < WRIST.stop:
        raise ValueError(
            f"demo {demo.source_id!r}: leader has {leader.shape[1]} columns; expected shoulder, "
            "elbow and wrist xyz (9) first"
        )
    times = control_times(demo, settings)
    n_steps = len(times)
    own_scene = scene is None
    if own_scene:
        scene = PepperScene(physics_rate_hz=settings.physics_rate_hz)
    elif scene.physics_rate_hz != settings.physics_rate_hz:
        raise ValueError(
            f"scene physics rate {scene.physics_rate_hz} Hz differs from settings "
            f"{settings.physics_rate_hz} Hz"
        )
    placement = settings.placement
    world = placement.to_world(leader[:, :9].reshape(-1, 3, 3))  # (T, 3, 3)
    hands = placement.hand_point(world[:, 1], world[:, 2])
    try:
        scene.add_human_arm(*_arm_lengths(leader))
        scene.reset_arm(REST_POSE)
        controller.reset(REST_POSE)
        pending_images = sorted(float(t) for t in image_times)
        images, shot_times = [], []
        frames = np.minimum(np.floor(times * demo.rate_hz + 1e-9).astype(int), demo.n_frames - 1)
        commands = np.empty((n_steps, 4))
        executed = np.empty((n_steps, 4))
        robot_hand = np.empty((n_steps, 3))
        hand_penetration = np.empty(n_steps)
        self_penetration = np.empty(n_steps)
        compute = np.empty(n_steps)
        physics_dt = 1.0 / settings.physics_rate_hz
        physics_steps = 0
        physics_angles = [scene.arm_angles()]
        last_frame = -1
        for k, (t, frame) in enumerate(zip(times, frames, strict=True)):
            new_frame = frame != last_frame
            if new_frame:
                scene.set_human_arm(*world[frame], hands[frame])
                last_frame = frame
            executed[k] = scene.arm_angles()
            robot_hand[k] = scene.hand_position()
            hand_penetration[k] = scene.hand_contact()
            self_penetration[k] = scene.self_penetration()
            observation = Observation(
                t=float(t),
                frame=int(frame),
                frame_time=float(frame / demo.rate_hz),
                new_frame=bool(new_frame),
                leader_frame=leader[frame],
                human_hand=hands[frame],
                robot_angles=executed[k].copy(),
            )
            start = time.perf_counter()
            command = np.asarray(controller.command(observation, float(t)), dtype=float)
            compute[k] = time.perf_counter() - start
            if command.shape != (4,) or not np.isfinite(command).all():
                raise ValueError(
                    f"controller {controller.name!r} returned {command!r} at t={t:.3f} s; "
                    "expected 4 finite angles"
                )
            commands[k] = command
            scene.command_arm(clip_to_limits(command))
            while pending_images and pending_images[0] <= t:
                images.append(scene.render(**(render_kwargs or {})))
                shot_times.append(float(t))
                pending_images.pop(0)
            next_control = (k + 1) / settings.control_rate_hz
            while physics_steps * physics_dt < next_control - 1e-12:
                scene.step()
                physics_steps += 1
                physics_angles.append(scene.arm_angles())
    finally:
        if own_scene:
            scene.close()
    if pending_images:
        logger.warning(
            "image times %s are after the trial's last step (%.2f s)", pending_images, times[-1]
        )
    return TrialResult(
        demo_id=demo.source_id,
        interaction=demo.interaction,
        controller=controller.name,
        control_rate_hz=settings.control_rate_hz,
        times=times,
        frames=frames,
        commands=commands,
        executed=executed,
        robot_hand=robot_hand,
        human_hand=hands[frames],
        human_wrist_body=leader[:, WRIST],
        compute_seconds=compute,
        images=tuple(images),
        image_times=tuple(shot_times),
        physics_rate_hz=settings.physics_rate_hz,
        executed_physics=np.array(physics_angles),
        hand_penetration=hand_penetration,
        self_penetration=self_penetration,
    )
