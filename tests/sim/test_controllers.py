"""Controllers: hard-coded timing in seconds, HSMM == offline GMR, HSMM+IK contact."""

import numpy as np
import pytest

from hsmm_study.data.pepper import REST_POSE
from hsmm_study.data.synthetic import synthetic_demo
from hsmm_study.interaction.prediction import predict_follower
from hsmm_study.sim.controllers import (
    SOURCE_BLEND_RETENTION,
    HardCodedController,
    HardCodedTiming,
    HSMMController,
    HSMMIKController,
    Observation,
    contact_states,
    hard_coded_schedule,
    state_hand_distances,
)
from hsmm_study.sim.kinematics import palm_position
from hsmm_study.sim.scene import HumanPlacement
from hsmm_study.sim.training import (
    FOLLOWER_DIMS,
    LEADER_DIMS,
    leader_features,
    trial_observations,
)
from tests.sim.conftest import segmented_params

INTERACTIONS = ("hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump")


def _observation(t, frame=0, new_frame=True, leader=None, hand=(0.3, -0.1, 0.9)):
    return Observation(
        t=t,
        frame=frame,
        new_frame=new_frame,
        leader_frame=np.zeros(9) if leader is None else leader,
        human_hand=np.asarray(hand, dtype=float),
        robot_angles=REST_POSE.copy(),
    )


def _hard_coded_commands(interaction, rate_hz, seconds, hands=None):
    controller = HardCodedController(interaction, start_displacement=None)
    controller.reset(REST_POSE)
    times = np.arange(int(round(seconds * rate_hz))) / rate_hz
    out = []
    for i, t in enumerate(times):
        hand = (0.3, -0.1, 0.9) if hands is None else hands[i]
        out.append(controller.command(_observation(t, hand=hand), t))
    return times, np.array(out)


@pytest.mark.parametrize("interaction", INTERACTIONS)
def test_hard_coded_is_the_same_at_30_and_100_hz(interaction):
    t30, q30 = _hard_coded_commands(interaction, 30.0, 5.0)
    t100, q100 = _hard_coded_commands(interaction, 100.0, 5.0)
    # common instants: every 0.1 s is frame 3k at 30 Hz and step 10k at 100 Hz
    np.testing.assert_allclose(q30[::3], q100[::10][: len(q30[::3])], atol=1e-12)
    assert np.ptp(q30, axis=0).max() > 0.5  # the schedule really moves the arm


def test_hard_coded_at_30_hz_is_the_source_per_frame_blend():
    timing = HardCodedTiming()
    schedule = hard_coded_schedule("handshake", timing)
    frames = [int(round(t * 30.0)) for t, _ in schedule]
    n = 120
    q = REST_POSE.copy()
    expected = [q.copy()]
    for frame in range(n - 1):
        goal = [g for f, (_, g) in zip(frames, schedule, strict=True) if f <= frame][-1]
        q = SOURCE_BLEND_RETENTION * q + (1 - SOURCE_BLEND_RETENTION) * goal
        expected.append(q.copy())
    controller = HardCodedController("handshake", timing, start_displacement=None)
    found = [controller.command_at(k / 30.0) for k in range(n)]
    np.testing.assert_allclose(found, expected, atol=1e-12)


def test_handshake_schedule_shakes_three_times_every_8_frames_at_30_hz():
    schedule = hard_coded_schedule("handshake")
    times = np.array([t for t, _ in schedule])
    shake_times = times[1:-1]
    np.testing.assert_allclose(np.diff(shake_times), 8.0 / 30.0, atol=1e-12)
    assert len(shake_times) == 6  # three shakes: down, up


def test_hard_coded_ignores_the_human_after_the_start():
    still = [(0.3, -0.1, 0.9)] * 300
    moving = [(0.3 + 0.2 * np.sin(i / 7), -0.1, 0.9) for i in range(300)]
    _, a = _hard_coded_commands("rocket_fist_bump", 100.0, 3.0, still)
    _, b = _hard_coded_commands("rocket_fist_bump", 100.0, 3.0, moving)
    np.testing.assert_array_equal(a, b)


def test_hard_coded_waits_at_rest_until_the_human_moves():
    controller = HardCodedController("handshake", start_displacement=0.05)
    controller.reset(REST_POSE)
    for k in range(50):
        q = controller.command(_observation(k / 100, hand=(0.3, -0.1, 0.9)), k / 100)
        np.testing.assert_allclose(q, REST_POSE, atol=1e-12)
    controller.command(_observation(0.5, hand=(0.3, -0.1, 0.97)), 0.5)
    assert controller.start_time == pytest.approx(0.5)
    q = controller.command(_observation(1.0, hand=(0.3, -0.1, 0.97)), 1.0)
    assert np.abs(q - REST_POSE).max() > 0.2


def test_unknown_interaction_is_a_value_error():
    with pytest.raises(ValueError, match="no hard-coded controller"):
        HardCodedController("hug")


@pytest.fixture(scope="module")
def handshake_params():
    demos = [synthetic_demo("handshake", random_state=seed) for seed in range(4)]
    X, lengths = trial_observations(demos)
    return segmented_params(X, lengths, n_states=5)


def test_streaming_controller_equals_offline_prediction(handshake_params):
    demo = synthetic_demo("handshake", random_state=11)
    offline = predict_follower(
        handshake_params, leader_features(demo.leader), LEADER_DIMS, FOLLOWER_DIMS
    ).mean
    controller = HSMMController(handshake_params)
    controller.reset(REST_POSE)
    found = []
    for frame in range(demo.n_frames):
        # two control steps per recorded frame: the filter advances once per frame
        for sub in range(2):
            t = (2 * frame + sub) / 60.0
            obs = _observation(t, frame, sub == 0, demo.leader[frame])
            q = controller.command(obs, t)
        found.append(q)
    np.testing.assert_allclose(found, offline, atol=1e-9)
    assert controller.state.n_steps == demo.n_frames


def test_smoothing_is_a_first_order_low_pass(handshake_params):
    demo = synthetic_demo("handshake", random_state=12)
    raw, smooth = (
        HSMMController(handshake_params),
        HSMMController(handshake_params, smoothing_s=0.1),
    )
    a, b = [], []
    for frame in range(demo.n_frames):
        t = frame / 30.0
        obs = _observation(t, frame, True, demo.leader[frame])
        a.append(raw.command(obs, t))
        b.append(smooth.command(obs, t))
    a, b = np.array(a), np.array(b)
    alpha = 1.0 - np.exp(-(1 / 30.0) / 0.1)
    np.testing.assert_allclose(b[1:], b[:-1] + alpha * (a[1:] - b[:-1]), atol=1e-12)
    assert np.abs(np.diff(b, 2, axis=0)).mean() < np.abs(np.diff(a, 2, axis=0)).mean()


def test_contact_states_are_the_closest_approach(handshake_params):
    placement = HumanPlacement()
    distance = state_hand_distances(handshake_params, placement)
    chosen = contact_states(handshake_params, placement, margin=0.0)
    np.testing.assert_array_equal(chosen, [int(np.argmin(distance))])
    wide = contact_states(handshake_params, placement, margin=10.0)
    np.testing.assert_array_equal(wide, np.arange(handshake_params.n_states))
    # the distance is Pepper's palm centre at the state's mean angles to the placed human wrist
    means = np.asarray(handshake_params.means)
    k = int(chosen[0])
    expected = np.linalg.norm(palm_position(means[k, 6:10]) - placement.to_world(means[k, :3]))
    assert distance[k] == pytest.approx(expected)


def test_ik_controller_reaches_in_contact_and_equals_hsmm_without(handshake_params):
    demo = synthetic_demo("handshake", random_state=13)
    hand = np.array([0.25, -0.12, 0.85])
    everywhere = HSMMIKController(
        HSMMController(handshake_params), np.arange(handshake_params.n_states)
    )
    nowhere = HSMMIKController(HSMMController(handshake_params), np.array([], dtype=int))
    plain = HSMMController(handshake_params)
    for c in (everywhere, nowhere, plain):
        c.reset(REST_POSE)
    for frame in range(30):
        t = frame / 30.0
        obs = _observation(t, frame, True, demo.leader[frame], hand=hand)
        q_all, q_none, q_plain = (c.command(obs, t) for c in (everywhere, nowhere, plain))
        np.testing.assert_allclose(q_none, q_plain, atol=1e-12)
        assert everywhere.contact_weight == pytest.approx(1.0)
        assert np.linalg.norm(palm_position(q_all) - hand) < min(
            0.01, np.linalg.norm(palm_position(q_plain) - hand)
        )


def test_ik_standoff_meets_the_human_hand_instead_of_passing_through(handshake_params):
    demo = synthetic_demo("handshake", random_state=13)
    hand = np.array([0.25, -0.12, 0.85])
    meet = HSMMIKController(HSMMController(handshake_params), np.arange(handshake_params.n_states),
                            standoff=0.07)
    plain = HSMMController(handshake_params)
    for c in (meet, plain):
        c.reset(REST_POSE)
    for frame in range(30):
        t = frame / 30.0
        obs = _observation(t, frame, True, demo.leader[frame], hand=hand)
        q_meet, q_plain = meet.command(obs, t), plain.command(obs, t)
        gap = palm_position(q_meet) - hand
        assert np.linalg.norm(gap) == pytest.approx(0.07, abs=0.01)
        # on the side Pepper's palm approaches from
        approach = palm_position(q_plain) - hand
        assert np.dot(gap, approach) > 0
    with pytest.raises(ValueError, match="standoff must be >= 0"):
        HSMMIKController(HSMMController(handshake_params), [0], standoff=-0.1)


def test_ik_runs_only_in_contact_and_starts_from_the_hsmm_posture(handshake_params):
    demo = synthetic_demo("handshake", random_state=14)
    n_states = handshake_params.n_states
    plain = HSMMController(handshake_params)
    plain.reset(REST_POSE)
    first = _observation(0.0, 0, True, demo.leader[0])
    q_plain = plain.command(first, 0.0)
    probs = plain.state_probs
    # contact = the least probable state: below the threshold, the command is the HSMM's
    unlikely = int(np.argmin(probs))
    threshold = float(probs[unlikely]) + 1e-6
    outside = HSMMIKController(
        HSMMController(handshake_params), [unlikely], min_contact_weight=threshold
    )
    outside.reset(REST_POSE)
    far_hand = np.array([0.3, -0.1, 0.9])
    q_out = outside.command(_observation(0.0, 0, True, demo.leader[0], hand=far_hand), 0.0)
    np.testing.assert_array_equal(q_out, q_plain)
    assert outside.contact_weight < threshold
    # in contact, with the human's hand where the HSMM posture already puts Pepper's hand,
    # the regularised IK keeps that posture
    inside = HSMMIKController(HSMMController(handshake_params), np.arange(n_states))
    inside.reset(REST_POSE)
    q_h = q_plain
    on_hand = _observation(0.0, 0, True, demo.leader[0], hand=palm_position(q_h))
    np.testing.assert_allclose(inside.command(on_hand, 0.0), q_h, atol=1e-6)
    with pytest.raises(ValueError, match="min_contact_weight"):
        HSMMIKController(HSMMController(handshake_params), [0], min_contact_weight=0.0)
