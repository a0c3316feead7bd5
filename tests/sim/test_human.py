"""The human model (responsive vs replay) and the sensing of the human (latency, noise)."""

from dataclasses import replace

import numpy as np
import pytest

from hsmm_study.data.pepper import REST_POSE
from hsmm_study.data.synthetic import synthetic_demo
from hsmm_study.sim.config import HumanKind, PepperTrialsConfig
from hsmm_study.sim.controllers import HSMMController
from hsmm_study.sim.ik import solve_ik
from hsmm_study.sim.metrics import contact_phase
from hsmm_study.sim.scene import HumanPlacement, PepperScene
from hsmm_study.sim.training import trial_observations
from hsmm_study.sim.trial import (
    HumanModel,
    Sensing,
    TrialSettings,
    minimum_jerk,
    run_trial,
    trial_settings,
)
from tests.sim.conftest import segmented_params

REPLAY = HumanModel(kind="replay")
SETTINGS = TrialSettings(max_seconds=2.5, sensing=Sensing(latency_frames=0))


@pytest.fixture(scope="module")
def demo():
    return synthetic_demo("handshake", random_state=21)


@pytest.fixture(scope="module")
def scene():
    with PepperScene() as s:
        yield s


class StillController:
    """Holds Pepper's arm at fixed angles whatever it sees."""

    name = "still"

    def __init__(self, angles):
        self.angles = np.asarray(angles, dtype=float)
        self.seen: list[np.ndarray] = []

    def reset(self, initial_angles) -> None:
        self.seen = []

    def command(self, observation, t):
        self.seen.append(np.asarray(observation.human_hand).copy())
        return self.angles


def _recorded_hands(demo, result, placement):
    world = placement.to_world(demo.leader[result.frames, :9].reshape(-1, 3, 3))
    return placement.hand_point(world[:, 1], world[:, 2])


def test_minimum_jerk_profile():
    np.testing.assert_allclose(minimum_jerk([-1.0, 0.0, 0.5, 1.0, 2.0]), [0, 0, 0.5, 1, 1])


def test_the_responsive_human_moves_towards_a_still_robot_hand_and_replay_does_not(demo, scene):
    placement = SETTINGS.placement
    contact = np.flatnonzero(contact_phase(demo.leader[:, 6:9]))
    middle = contact[len(contact) // 2]
    world = placement.to_world(demo.leader[middle, :9].reshape(3, 3))
    target = placement.hand_point(world[1], world[2])
    # Pepper's palm held still 8 cm below the recorded hand in the middle of the contact phase
    still = StillController(solve_ik(target - [0.0, 0.0, 0.08], REST_POSE, n_iter=100).angles)
    human = HumanModel()
    responsive = run_trial(demo, still, replace(SETTINGS, human=human), scene=scene)
    seen = np.array(still.seen)
    replay = run_trial(demo, still, replace(SETTINGS, human=REPLAY), scene=scene)
    recorded = _recorded_hands(demo, responsive, placement)
    np.testing.assert_array_equal(replay.human_hand, recorded)
    assert not replay.human_correction.any()
    np.testing.assert_allclose(replay.robot_hand[-1], responsive.robot_hand[-1], atol=1e-6)
    robot = responsive.robot_hand
    onset = contact[0] / demo.rate_hz + human.delay_s
    before = responsive.times <= onset
    np.testing.assert_array_equal(responsive.human_hand[before], recorded[before])
    # fully on (ramp done, contact phase not over): the meeting point, gain of the way
    full = (responsive.times >= onset + human.ramp_s) & (
        responsive.times < (contact[-1] + 1) / demo.rate_hz)
    assert full.sum() >= 20
    gap = np.linalg.norm(robot[full] - recorded[full], axis=1)
    assert gap.max() < human.max_correction / human.gain  # no clipping here
    np.testing.assert_allclose(responsive.human_hand[full],
                               recorded[full] + human.gain * (robot[full] - recorded[full]),
                               atol=1e-4)
    moved = np.linalg.norm(robot - responsive.human_hand, axis=1)
    assert np.all(moved <= np.linalg.norm(robot - recorded, axis=1) + 1e-9)
    # the controller saw the moved hand, captured once per recorded frame
    np.testing.assert_array_equal(seen, responsive.sensed_human_hand)
    new = np.r_[True, np.diff(responsive.frames) > 0]
    np.testing.assert_array_equal(responsive.sensed_human_hand[new], responsive.human_hand[new])
    assert np.abs(responsive.sensed_human_hand - recorded).max() > 0.01


def test_the_correction_is_clipped_and_absent_for_the_hand_wave(demo):
    human = HumanModel(gain=1.0, max_correction=0.05)
    step = human.correction(1.0, np.zeros(3), np.array([0.3, 0.4, 0.0]))
    np.testing.assert_allclose(step, [0.03, 0.04, 0.0])
    times = np.arange(0, 5, 0.01)
    assert human.ramp("hand_wave", demo.leader[:, 6:9], demo.rate_hz, times).max() == 0
    assert human.ramp("handshake", demo.leader[:, 6:9], demo.rate_hz, times).max() == 1
    assert REPLAY.ramp("handshake", demo.leader[:, 6:9], demo.rate_hz, times).max() == 0
    with pytest.raises(ValueError, match="HumanModel.kind"):
        HumanModel(kind="mirror")
    with pytest.raises(ValueError, match="HumanModel.gain"):
        HumanModel(gain=1.5)


def test_one_frame_of_latency_shifts_the_commands_by_exactly_one_frame(demo, scene):
    demos = [synthetic_demo("handshake", random_state=seed) for seed in range(3)]
    controller = HSMMController(segmented_params(*trial_observations(demos), n_states=4))
    # control at the recording's rate: one frame is one control step
    settings = replace(SETTINGS, control_rate_hz=demo.rate_hz, human=REPLAY)
    now = run_trial(demo, controller, settings, scene=scene)
    late = run_trial(demo, controller, replace(settings, sensing=Sensing(latency_frames=1)),
                     scene=scene)
    assert np.ptp(now.commands, axis=0).max() > 0.1
    np.testing.assert_array_equal(late.commands[1:], now.commands[:-1])
    np.testing.assert_array_equal(late.commands[0], now.commands[0])
    np.testing.assert_array_equal(late.sensed_frames, np.maximum(now.frames - 1, 0))
    np.testing.assert_array_equal(late.human_hand, now.human_hand)  # the human is not late


def test_sensed_frames_lag_at_100_hz_and_noise_is_seeded(demo, scene):
    still = StillController([1.5, -0.1, 1.5, 0.1])
    settings = replace(SETTINGS, human=REPLAY, max_seconds=1.0,
                       sensing=Sensing(latency_frames=2, noise_m=0.01, seed=3))
    first = run_trial(demo, still, settings, scene=scene)
    np.testing.assert_array_equal(first.sensed_frames, np.maximum(first.frames - 2, 0))
    recorded = _recorded_hands(demo, first, settings.placement)
    noise = first.sensed_human_hand - recorded[np.searchsorted(first.frames, first.sensed_frames)]
    assert 0.005 < noise.std() < 0.015
    again = run_trial(demo, still, settings, scene=scene)
    np.testing.assert_array_equal(again.sensed_human_hand, first.sensed_human_hand)
    other = run_trial(demo, still, replace(settings, sensing=replace(settings.sensing, seed=4)),
                      scene=scene)
    assert not np.allclose(other.sensed_human_hand, first.sensed_human_hand)
    with pytest.raises(ValueError, match="latency_frames"):
        Sensing(latency_frames=-1)


def test_the_sim_config_reaches_the_trial_settings():
    sim = PepperTrialsConfig(human=HumanKind.replay, human_gain=0.3, human_delay_s=0.1,
                             human_ramp_s=0.5, human_max_correction=0.05,
                             tracking_latency_frames=3, tracking_noise_m=0.02, noise_seed=7,
                             extension_fraction=0.7)
    placement = HumanPlacement(height_offset=0.0)
    settings = trial_settings(sim, placement)
    assert settings.placement == placement
    assert settings.human == HumanModel(kind="replay", gain=0.3, delay_s=0.1, ramp_s=0.5,
                                        max_correction=0.05, extension_fraction=0.7)
    assert settings.sensing == Sensing(latency_frames=3, noise_m=0.02, seed=7)
    defaults = trial_settings(PepperTrialsConfig(), placement)
    assert defaults.human == HumanModel() and defaults.sensing == Sensing()
