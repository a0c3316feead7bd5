"""Headless trials of every controller, the scene, and offscreen rendering."""

from dataclasses import replace

import numpy as np
import pytest

from hsmm_study.data.pepper import REST_POSE
from hsmm_study.data.synthetic import synthetic_demo
from hsmm_study.sim.controllers import (
    HardCodedController,
    HSMMController,
    HSMMIKController,
    contact_states,
)
from hsmm_study.sim.metrics import CONDITIONAL_METRICS, METRIC_NAMES, trial_metrics
from hsmm_study.sim.scene import HumanPlacement, PepperScene
from hsmm_study.sim.training import trial_observations
from hsmm_study.sim.trial import HumanModel, TrialSettings, control_times, run_trial
from tests.sim.conftest import segmented_params

SETTINGS = TrialSettings(control_rate_hz=100.0, physics_rate_hz=240.0, max_seconds=3.0)


@pytest.fixture(scope="module")
def demo():
    return synthetic_demo("handshake", random_state=21)


@pytest.fixture(scope="module")
def params():
    demos = [synthetic_demo("handshake", random_state=seed) for seed in range(4)]
    return segmented_params(*trial_observations(demos), n_states=5)


@pytest.fixture(scope="module")
def scene():
    with PepperScene(physics_rate_hz=SETTINGS.physics_rate_hz) as s:
        yield s


def _controllers(params):
    contact = contact_states(params, SETTINGS.placement)
    return [
        HardCodedController("handshake"),
        HSMMController(params),
        HSMMController(params, smoothing_s=0.05, name="hsmm_smooth"),
        HSMMIKController(HSMMController(params), contact),
    ]


@pytest.mark.slow
def test_every_controller_runs_headless_with_finite_metrics(demo, params, scene):
    for controller in _controllers(params):
        result = run_trial(demo, controller, SETTINGS, scene=scene)
        assert len(result.times) == 300
        metrics = trial_metrics(result)
        assert set(METRIC_NAMES) - set(metrics) <= set(CONDITIONAL_METRICS)
        for name, value in metrics.items():
            assert np.isfinite(value), (controller.name, name, value)
        if metrics["contact_reached"]:
            assert 0.0 <= metrics["time_to_first_contact"] <= result.times[-1]
        assert metrics["compute_max_ms"] >= metrics["compute_median_ms"] > 0
        assert 0.0 <= metrics["limit_violation_fraction"] <= 1.0


def test_the_human_replays_at_its_recorded_rate(demo, params, scene):
    settings = replace(SETTINGS, human=HumanModel(kind="replay"))
    result = run_trial(demo, HSMMController(params), settings, scene=scene)
    np.testing.assert_array_equal(result.times, control_times(demo, SETTINGS))
    np.testing.assert_allclose(np.diff(result.times), 1.0 / SETTINGS.control_rate_hz)
    np.testing.assert_array_equal(result.frames, np.floor(result.times * demo.rate_hz + 1e-9))
    placement = SETTINGS.placement
    wrist = placement.to_world(demo.leader[result.frames, 6:9])
    elbow = placement.to_world(demo.leader[result.frames, 3:6])
    np.testing.assert_allclose(result.human_hand, placement.hand_point(elbow, wrist))


def test_executed_angles_follow_the_commands(demo, scene):
    result = run_trial(
        demo, HardCodedController("handshake", start_displacement=None), SETTINGS, scene=scene
    )
    np.testing.assert_allclose(result.executed[0], REST_POSE, atol=1e-9)
    # Pepper's motors (URDF effort 2.666-5.428 N m, velocity limits) follow the hard-coded
    # controller's stepped goals about 4 control steps late; the largest error is at the goal steps
    lag_steps = 4
    error = np.abs(result.executed[lag_steps:] - result.commands[:-lag_steps])
    assert error.mean() < 0.01
    assert error.max() < 0.25
    assert np.ptp(result.executed, axis=0).max() > 0.5


def test_placement_maps_the_body_frame_to_face_the_robot():
    placement = HumanPlacement(distance=0.9, lateral=-0.1, collar_height=1.4, height_offset=-0.5)
    np.testing.assert_allclose(placement.to_world([0.0, 0.0, 0.0]), [0.9, -0.1, 0.9])
    # the human's forward (+x body) is towards Pepper (-x world); their left is world -y
    np.testing.assert_allclose(placement.to_world([0.3, 0.2, -0.1]), [0.6, -0.3, 0.8])
    hand = placement.hand_point(np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.0, 0.0]))
    np.testing.assert_allclose(hand, [0.3 + placement.palm_offset, 0.0, 0.0])


def test_placement_rejects_non_finite_values():
    with pytest.raises(ValueError, match="height_offset"):
        HumanPlacement(height_offset=float("nan"))


def test_offscreen_frames_show_robot_and_human(demo, params, scene):
    result = run_trial(
        demo,
        HSMMController(params),
        SETTINGS,
        scene=scene,
        image_times=(0.0, 2.0),
        render_kwargs={"width": 64, "height": 48},
    )
    assert len(result.images) == 2 and result.image_times == (0.0, 2.0)
    for image in result.images:
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8
    # the arms moved between the two frames, so the pictures differ
    assert np.abs(result.images[0].astype(int) - result.images[1].astype(int)).sum() > 0


def test_human_arm_is_drawn(scene):
    scene.add_human_arm(0.28, 0.26)
    scene.set_human_arm([0.9, 0.0, -3.0], [0.9, 0.0, -3.2], [0.9, 0.0, -3.4], [0.9, 0.0, -3.5])
    hidden = scene.render(width=80, height=60)
    scene.set_human_arm([0.9, 0.1, 1.0], [0.8, 0.1, 0.8], [0.6, 0.0, 0.85], [0.55, 0.0, 0.85])
    shown = scene.render(width=80, height=60)
    assert np.abs(hidden.astype(int) - shown.astype(int)).sum() > 1000


def test_too_short_trial_is_a_value_error(demo):
    with pytest.raises(ValueError, match="control steps"):
        run_trial(
            demo,
            HardCodedController("handshake"),
            TrialSettings(control_rate_hz=100.0, max_seconds=0.02),
        )


def test_a_robot_model_without_peppers_joints_is_a_value_error(tmp_path):
    urdf = tmp_path / "box.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="box"><link name="base">'
        '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        "</inertial></link></robot>"
    )
    with pytest.raises(ValueError, match="RShoulderPitch"):
        PepperScene(urdf=str(urdf))


def test_hard_coded_trial_commands_are_the_same_at_30_and_100_hz(demo):
    # at NuiSI's 29.4 Hz the recorded frames fall between the control steps of both rates
    demo = demo.replace(rate_hz=29.4)
    commands = {}
    for rate in (30.0, 100.0):
        settings = TrialSettings(control_rate_hz=rate, physics_rate_hz=300.0, max_seconds=3.0)
        result = run_trial(demo, HardCodedController("handshake"), settings)
        commands[rate] = result.commands
    # common instants every 0.1 s: step 3k at 30 Hz, step 10k at 100 Hz
    n = len(commands[30.0][::3])
    np.testing.assert_allclose(commands[30.0][::3], commands[100.0][::10][:n], atol=1e-12)
    assert np.ptp(commands[30.0], axis=0).max() > 0.5


class _MinimumJerkReach:
    """Commands a 2.5 s minimum-jerk reach from rest, in closed form (rate-independent)."""

    name = "minimum_jerk"

    def reset(self, initial_angles):
        self.start = np.asarray(initial_angles, dtype=float)

    def command(self, observation, t):
        tau = min(t / 2.5, 1.0)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        return self.start + s * (np.deg2rad([51.0, -1.0, 74.0, 52.0]) - self.start)


def test_jerk_measure_of_one_motion_is_the_same_at_30_and_100_hz_control(demo):
    found = {}
    for rate in (30.0, 100.0):
        settings = TrialSettings(control_rate_hz=rate, physics_rate_hz=240.0, max_seconds=3.0)
        result = run_trial(demo, _MinimumJerkReach(), settings)
        assert len(result.executed_physics) == 3.0 * 240.0 + 1
        found[rate] = trial_metrics(result)["log_dimensionless_jerk"]
    assert found[30.0] == pytest.approx(found[100.0], abs=0.1)
