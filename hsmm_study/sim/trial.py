"""One simulated trial: a recorded human replayed in front of Pepper, one controller.

The human's frames advance at the demonstration's recorded rate (frame ``floor(t * rate)``
is shown at time t), moved towards Pepper's hand in the contact phase by the responsive
human model (:class:`HumanModel`; ``kind="replay"`` is the open loop); the controller,
called at ``control_rate_hz``, sees the human through :class:`Sensing` (a tracker frame
``latency_frames`` old, optional noise); its command, clipped to Pepper's limits, is the
position-control target of the right-arm joints (the URDF's effort and velocity limits);
the physics steps at the fixed ``physics_rate_hz`` (a control step runs every physics step
whose time has reached it, so the two rates need not divide each other).
"""

from __future__ import annotations

import logging
import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from hsmm_study.data.core import Demonstration
from hsmm_study.data.pepper import REST_POSE, clip_to_limits
from hsmm_study.sim.config import CONTACT_INTERACTIONS, HUMAN_MODELS, PepperTrialsConfig
from hsmm_study.sim.controllers import ELBOW, SHOULDER, WRIST, Controller, Observation
from hsmm_study.sim.metrics import contact_phase
from hsmm_study.sim.scene import HumanPlacement, PepperScene

logger = logging.getLogger(__name__)


def minimum_jerk(tau) -> np.ndarray:
    """The minimum-jerk profile ``10 tau^3 - 15 tau^4 + 6 tau^5`` of ``tau`` clipped to
    [0, 1]: 0 to 1 with zero velocity and acceleration at both ends."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


@dataclass(frozen=True)
class HumanModel:
    """How the replayed human reacts to Pepper (docs/simulation.md, "The human").

    ``kind="replay"``: open loop, the hand is where the recording has it. ``"responsive"``:
    in the contact phase of a contact interaction (``interactions``; the phase is
    :func:`hsmm_study.sim.metrics.contact_phase` of the recorded wrist) the hand is moved by
    ``c(t) = s(t) * clip(gain * (p_robot(t - delay_s) - h(t)), max_correction)``: ``h`` the
    recorded palm centre, ``p_robot`` Pepper's palm centre as it was ``delay_s`` earlier,
    so the meeting point is ``gain`` of the way from the recorded hand to Pepper's, and
    ``s`` a minimum-jerk ramp from 0 to 1 over ``ramp_s`` starting ``delay_s`` after the
    contact phase begins, back to 0 over ``ramp_s`` from its end. The wrist and the hand
    move by ``c``, the elbow by ``c / 2``, the shoulder stays.
    """

    kind: str = "responsive"
    gain: float = 0.5
    delay_s: float = 0.2
    ramp_s: float = 0.3
    max_correction: float = 0.15
    extension_fraction: float = 0.8
    interactions: tuple[str, ...] = CONTACT_INTERACTIONS

    def __post_init__(self):
        if self.kind not in HUMAN_MODELS:
            raise ValueError(f"HumanModel.kind must be one of {HUMAN_MODELS}, found {self.kind!r}")
        for name, low, high in (("gain", 0.0, 1.0), ("delay_s", 0.0, np.inf),
                                ("max_correction", 0.0, np.inf),
                                ("extension_fraction", 0.0, 1.0)):
            value = getattr(self, name)
            if not low <= value <= high:
                raise ValueError(f"HumanModel.{name} must be in [{low}, {high}], found {value!r}")
        if not self.ramp_s > 0:
            raise ValueError(f"HumanModel.ramp_s must be > 0 s, found {self.ramp_s!r}")

    def ramp(self, interaction: str, wrist_body: np.ndarray, rate_hz: float,
             times: np.ndarray) -> np.ndarray:
        """``s(t)`` (N,) at the control ``times``: 0 throughout for ``replay`` and for an
        interaction without contact."""
        times = np.asarray(times, dtype=float)
        if self.kind == "replay" or interaction not in self.interactions:
            return np.zeros(len(times))
        frames = np.flatnonzero(contact_phase(wrist_body, self.extension_fraction))
        onset, end = frames[0] / rate_hz, (frames[-1] + 1) / rate_hz
        rise = minimum_jerk((times - onset - self.delay_s) / self.ramp_s)
        return rise * (1.0 - minimum_jerk((times - end) / self.ramp_s))

    def correction(self, weight: float, recorded_hand: np.ndarray,
                   robot_hand: np.ndarray) -> np.ndarray:
        """``c`` (3,) for the ramp value ``weight`` and the palm centres (world)."""
        if weight <= 0.0:
            return np.zeros(3)
        step = self.gain * (np.asarray(robot_hand) - np.asarray(recorded_hand))
        length = float(np.linalg.norm(step))
        if length > self.max_correction:
            step = step * (self.max_correction / length)
        return weight * step


@dataclass(frozen=True)
class Sensing:
    """What the controller sees of the human: the tracker frame ``latency_frames`` recorded
    frames old (clamped at the first frame), with Gaussian noise of ``noise_m`` (m, per axis)
    on every tracked joint (shoulder, elbow, wrist; the palm centre moves with the wrist),
    drawn once per recorded frame from a generator seeded by ``seed`` and the
    demonstration's id (the same for every controller of a demonstration)."""

    latency_frames: int = 1
    noise_m: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not (isinstance(self.latency_frames, int | np.integer) and self.latency_frames >= 0):
            raise ValueError(
                f"Sensing.latency_frames must be an integer >= 0, found {self.latency_frames!r}"
            )
        if not (np.isfinite(self.noise_m) and self.noise_m >= 0):
            raise ValueError(f"Sensing.noise_m must be >= 0 m, found {self.noise_m!r}")

    def noise(self, demo_id: str, n_frames: int) -> np.ndarray:
        """The noise (T, 3, 3) of shoulder, elbow and wrist in every recorded frame."""
        if self.noise_m == 0:
            return np.zeros((n_frames, 3, 3))
        rng = np.random.default_rng([int(self.seed), zlib.crc32(demo_id.encode())])
        return rng.normal(0.0, self.noise_m, (n_frames, 3, 3))


@dataclass(frozen=True)
class TrialSettings:
    """Rates (Hz), the human's placement, an optional cut-off of the replay (s), the human
    model and the sensing of the human."""

    control_rate_hz: float = 100.0
    physics_rate_hz: float = 240.0
    placement: HumanPlacement = field(default_factory=HumanPlacement)
    max_seconds: float | None = None
    human: HumanModel = field(default_factory=HumanModel)
    sensing: Sensing = field(default_factory=Sensing)

    def __post_init__(self):
        for name in ("control_rate_hz", "physics_rate_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TrialSettings.{name} must be > 0, found {getattr(self, name)}")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise ValueError(
                f"TrialSettings.max_seconds must be > 0 or None, found {self.max_seconds}"
            )


def trial_settings(sim: PepperTrialsConfig, placement: HumanPlacement) -> TrialSettings:
    """The trial settings of the ``sim`` config group at one placement."""
    return TrialSettings(
        control_rate_hz=sim.control_rate_hz,
        physics_rate_hz=sim.physics_rate_hz,
        placement=placement,
        max_seconds=sim.max_seconds,
        human=HumanModel(kind=str(sim.human), gain=sim.human_gain, delay_s=sim.human_delay_s,
                         ramp_s=sim.human_ramp_s, max_correction=sim.human_max_correction,
                         extension_fraction=sim.extension_fraction),
        sensing=Sensing(latency_frames=int(sim.tracking_latency_frames),
                        noise_m=sim.tracking_noise_m, seed=int(sim.noise_seed)),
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
    human_hand: np.ndarray  # (N, 3) world, the human's palm centre as moved (HumanModel)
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
    # (N, 3) world: the human model's correction of the recorded palm centre (0: none)
    human_correction: np.ndarray | None = None
    # (N,) the recorded frame the controller saw (Sensing: frames - latency, clamped at 0)
    sensed_frames: np.ndarray | None = None
    # (N, 3) world: the human palm centre the controller saw (delayed, noisy)
    sensed_human_hand: np.ndarray | None = None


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
    human, sensing = settings.human, settings.sensing
    ramp = human.ramp(demo.interaction, leader[:, WRIST], demo.rate_hz, times)
    delay_steps = int(round(human.delay_s * settings.control_rate_hz))
    noise = sensing.noise(demo.source_id, demo.n_frames)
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
        human_hand = np.empty((n_steps, 3))
        correction = np.zeros((n_steps, 3))
        sensed_frames = np.empty(n_steps, dtype=int)
        sensed_hand = np.empty((n_steps, 3))
        hand_penetration = np.empty(n_steps)
        self_penetration = np.empty(n_steps)
        compute = np.empty(n_steps)
        physics_dt = 1.0 / settings.physics_rate_hz
        physics_steps = 0
        physics_angles = [scene.arm_angles()]
        last_frame = last_sensed = -1
        # what the tracker captured, one entry per recorded frame shown: (frame, shoulder,
        # elbow, wrist (3, 3) world with noise, palm centre (3,) world with noise)
        captured: list[tuple[int, np.ndarray, np.ndarray]] = []
        for k, (t, frame) in enumerate(zip(times, frames, strict=True)):
            executed[k] = scene.arm_angles()
            robot_hand[k] = scene.hand_position()
            correction[k] = human.correction(ramp[k], hands[frame],
                                             robot_hand[max(k - delay_steps, 0)])
            arm = world[frame] + correction[k] * np.array([[0.0], [0.5], [1.0]])
            human_hand[k] = hands[frame] + correction[k]
            if frame != last_frame or correction[k].any() or correction[k - 1].any():
                scene.set_human_arm(*arm, human_hand[k])
            if frame != last_frame:
                captured.append((int(frame), arm + noise[frame],
                                 human_hand[k] + noise[frame, 2]))
                last_frame = frame
            hand_penetration[k] = scene.hand_contact()
            self_penetration[k] = scene.self_penetration()
            seen = _latest_capture(captured, frame - sensing.latency_frames)
            sensed_frames[k], sensed_hand[k] = seen[0], seen[2]
            leader_frame = leader[seen[0]].copy()
            leader_frame[:9] = placement.to_body(seen[1]).ravel()
            observation = Observation(
                t=float(t),
                frame=int(seen[0]),
                # when the frame reached the controller: the recorded time of the frame shown
                frame_time=float(frame / demo.rate_hz),
                new_frame=bool(seen[0] != last_sensed),
                leader_frame=leader_frame,
                human_hand=seen[2].copy(),
                robot_angles=executed[k].copy(),
            )
            last_sensed = seen[0]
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
        human_hand=human_hand,
        human_wrist_body=leader[:, WRIST],
        compute_seconds=compute,
        images=tuple(images),
        image_times=tuple(shot_times),
        physics_rate_hz=settings.physics_rate_hz,
        executed_physics=np.array(physics_angles),
        hand_penetration=hand_penetration,
        self_penetration=self_penetration,
        human_correction=correction,
        sensed_frames=sensed_frames,
        sensed_human_hand=sensed_hand,
    )


def _latest_capture(captured: list, frame: int):
    """The last capture of a frame <= ``frame`` (the first capture when there is none)."""
    for entry in reversed(captured):
        if entry[0] <= frame:
            return entry
    return captured[0]
