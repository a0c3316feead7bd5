import numpy as np
import pytest
from scipy.optimize import least_squares

from hsmm_study.data import pepper
from hsmm_study.data.core import Demonstration
from hsmm_study.data.nuisi import read_nuisi_npz
from hsmm_study.data.retarget import (
    angle_jumps,
    arm_positions,
    clipped_fractions,
    pepper_arm,
    retarget_right_arm,
    retarget_right_arm_detailed,
    scaled_arm,
)
from hsmm_study.sim.kinematics import arm_points, forward_kinematics, palm_position
from tests.conftest import shared_path

PEPPER_UPPER = float(np.linalg.norm(pepper.ELBOW_OFFSET))
PEPPER_FORE = float(np.linalg.norm(pepper.WRIST_OFFSET))


def random_angles(rng, n, margin=0.1):
    limits = pepper.RIGHT_ARM_LIMITS
    return rng.uniform(limits[:, 0] + margin, limits[:, 1] - margin, size=(n, 4))


def random_regular_poses(rng, n):
    """Random poses inside the limits, away from the singular ones: elbow roll >= 15 deg
    (elbow yaw moves the wrist) and shoulder roll at least 10 deg from -85.3 deg (where the
    upper arm lies along the shoulder-pitch axis)."""
    limits = pepper.RIGHT_ARM_LIMITS
    angles = rng.uniform(limits[:, 0], limits[:, 1], size=(4 * n, 4))
    angles[:, 3] = rng.uniform(np.deg2rad(15.0), limits[3, 1], size=4 * n)
    singular_roll = -np.pi / 2 - np.arctan2(pepper.ELBOW_OFFSET[1], pepper.ELBOW_OFFSET[0])
    keep = np.abs(angles[:, 1] - singular_roll) > np.deg2rad(10.0)
    return angles[keep][:n]


def test_round_trip_through_pepper_arm_points_recovers_the_hand(rng):
    # angles -> the robot's own arm points (the URDF's chain) -> retarget -> angles -> hand
    angles = random_regular_poses(rng, 5000)
    points = arm_points(angles)[:, :3].reshape(-1, 9)  # shoulder, elbow, wrist (world)
    back = retarget_right_arm(points, independent_frames=True)
    error = np.linalg.norm(forward_kinematics(back) - forward_kinematics(angles), axis=1)
    assert np.median(error) < 1e-3
    assert np.percentile(error, 95) < 3e-3
    assert error.max() < 1e-6
    np.testing.assert_allclose(back, angles, atol=1e-8)


def test_round_trip_near_the_shoulder_singularity_keeps_the_hand(rng):
    # there two exact solutions lie inside the limits: angles may differ, the hand may not
    limits = pepper.RIGHT_ARM_LIMITS
    angles = rng.uniform(limits[:, 0], limits[:, 1], size=(2000, 4))
    angles[:, 3] = rng.uniform(np.deg2rad(15.0), limits[3, 1], size=2000)
    back = retarget_right_arm(arm_points(angles)[:, :3].reshape(-1, 9), independent_frames=True)
    error = np.linalg.norm(forward_kinematics(back) - forward_kinematics(angles), axis=1)
    assert error.max() < 1e-6


def test_arm_positions_with_pepper_lengths_are_the_urdf_arm_points(rng):
    angles = random_angles(rng, 200)
    points = arm_points(angles)[:, :3]
    positions = arm_positions(angles, PEPPER_UPPER, PEPPER_FORE, shoulder=points[:, 0])
    np.testing.assert_allclose(positions.reshape(-1, 3, 3), points, atol=1e-12)


def test_forward_then_inverse_recovers_angles_inside_limits(rng):
    angles = random_regular_poses(rng, 500)
    positions = arm_positions(angles, 0.3, 0.25, shoulder=rng.normal(size=3))
    np.testing.assert_allclose(retarget_right_arm(positions, independent_frames=True), angles,
                               atol=1e-9)


def test_segment_lengths_are_kept(rng):
    positions = arm_positions(random_angles(rng, 50), 0.31, 0.24)
    upper = np.linalg.norm(positions[:, 3:6] - positions[:, 0:3], axis=1)
    fore = np.linalg.norm(positions[:, 6:9] - positions[:, 3:6], axis=1)
    np.testing.assert_allclose(upper, 0.31, atol=1e-12)
    np.testing.assert_allclose(fore, 0.24, atol=1e-12)


def test_frame_convention_arm_down_and_forward():
    # pitch pi/2 points the upper arm down (-z), up to the URDF's 15 mm elbow offset; elbow
    # roll pi/2 with yaw pi/2 points the forearm forward (+x) up to the -9 deg elbow pitch
    positions = arm_positions([[np.pi / 2, 0.0, np.pi / 2, np.pi / 2]], 1.0, 1.0)
    np.testing.assert_allclose(positions[0, 3:6], [0, -0.0825, -0.9966], atol=1e-3)
    forearm = positions[0, 6:9] - positions[0, 3:6]
    np.testing.assert_allclose(forearm, [np.cos(0.157079), 0, np.sin(0.157079)], atol=1e-3)
    # negative shoulder roll moves the right arm outwards, to -y
    side = arm_positions([[0.0, -1.0, 0.0, 0.5]])
    assert side[0, 4] < -0.2


def test_angles_outside_limits_are_clipped_and_the_palm_kept(rng):
    angles = np.array([[0.3, 0.4, 0.2, 0.8]])  # shoulder roll 0.4 is above its limit
    raw = retarget_right_arm(arm_positions(angles), clip=False)
    np.testing.assert_allclose(raw, angles, atol=1e-9)
    result = retarget_right_arm_detailed(arm_positions(angles))
    assert result.angles[0, 1] == pepper.RIGHT_ARM_LIMITS[1, 1]
    assert result.at_limit[0].tolist() == [False, True, False, False]
    assert not pepper.outside_limits(result.angles).any()
    # clipping joint by joint (main's retargeting) leaves the palm further away
    target = scaled_arm(arm_positions(angles))[:, 9:]
    naive = np.linalg.norm(pepper_arm(pepper.clip_to_limits(angles))[:, 9:] - target, axis=1)
    assert result.hand_error[0] < naive[0] - 0.01


def test_pepper_arm_palm_is_the_kinematics_palm_centre(rng):
    angles = random_angles(rng, 100)
    shoulder = arm_points(angles)[:, 0]
    np.testing.assert_allclose(pepper_arm(angles)[:, 9:] + shoulder, palm_position(angles),
                               atol=1e-12)


def test_reachability_oracle_poses_from_forward_kinematics_are_recovered(rng):
    # any in-limit pose (singular ones too) on an arm of other lengths: its palm is reached
    angles = random_angles(rng, 3000, margin=0.0)
    positions = arm_positions(angles, 0.33, 0.21, shoulder=rng.normal(size=3))
    result = retarget_right_arm_detailed(positions, independent_frames=True)
    assert result.hand_error.max() < 1e-4
    assert result.reached.all()
    target = scaled_arm(positions)[:, 9:]
    reached = np.linalg.norm(pepper_arm(result.angles)[:, 9:] - target, axis=1)
    assert reached.max() < 1e-4


def _noisy_round_trip(seed, n):
    """Hand errors (m) of in-limit poses retargeted from Pepper's arm points with 1 mm noise."""
    generator = np.random.default_rng(seed)
    angles = random_angles(generator, n, margin=0.0)
    points = arm_points(angles)[:, :3].reshape(-1, 9)
    points = points + generator.normal(scale=1e-3, size=points.shape)
    back = retarget_right_arm(points, independent_frames=True)
    hand = np.linalg.norm(forward_kinematics(back) - forward_kinematics(angles), axis=1)
    palm = np.linalg.norm(palm_position(back) - palm_position(angles), axis=1)
    return hand, palm


def test_noisy_arm_points_keep_the_hand_within_15_mm():
    hand, palm = _noisy_round_trip(seed=0, n=2000)
    assert hand.max() < 0.015
    assert palm.max() < 0.015


@pytest.mark.slow
def test_noisy_arm_points_keep_the_hand_within_15_mm_on_20000_poses():
    hand, palm = _noisy_round_trip(seed=1, n=20000)
    assert hand.max() < 0.015
    assert palm.max() < 0.015


def test_beyond_reach_gives_the_closest_palm_with_clipping_reported():
    # the upper arm across the body and up, the forearm back to the left: no in-limit pose
    # puts the palm there
    shoulder = np.zeros(3)
    elbow = 0.3 * np.array([0.2, 0.8, 0.55]) / np.linalg.norm([0.2, 0.8, 0.55])
    wrist = elbow + 0.25 * np.array([-0.7, 0.6, 0.2]) / np.linalg.norm([-0.7, 0.6, 0.2])
    positions = np.concatenate([shoulder, elbow, wrist])[None]
    result = retarget_right_arm_detailed(positions)
    target = scaled_arm(positions)[0, 9:]

    # second implementation: scipy's bounded least squares on the palm alone, many starts
    def palm_residual(q):
        return pepper_arm(q[None])[0, 9:] - target

    limits = pepper.RIGHT_ARM_LIMITS
    starts = np.random.default_rng(3).uniform(limits[:, 0], limits[:, 1], size=(8, 4))
    closest = min(
        np.linalg.norm(least_squares(palm_residual, start, bounds=(limits[:, 0],
                                     limits[:, 1])).fun)
        for start in starts
    )
    assert closest > 0.02  # really beyond reach
    assert result.hand_error[0] < closest + 5e-4
    assert not result.reached[0]
    assert result.at_limit[0].any()
    assert not pepper.outside_limits(result.angles).any()


def _smooth_trajectory(n=400):
    """Angles (n, 4) moving smoothly (< 1.5 degrees per frame) out of Pepper's limits (shoulder
    roll above -0.5 degrees, elbow roll above 89.5 degrees) and back."""
    time = np.linspace(0.0, 1.0, n)
    return np.column_stack([
        np.deg2rad(40.0) + np.deg2rad(50.0) * np.sin(2 * np.pi * time),
        np.deg2rad(-30.0) + np.deg2rad(45.0) * np.sin(2 * np.pi * time),
        np.deg2rad(60.0) * np.cos(2 * np.pi * time),
        np.deg2rad(70.0) + np.deg2rad(40.0) * np.sin(4 * np.pi * time) ** 2,
    ])


def test_smooth_trajectory_gives_continuous_angles():
    angles = _smooth_trajectory()
    assert np.abs(np.diff(angles, axis=0)).max() < np.deg2rad(1.5)
    positions = arm_positions(angles, 0.3, 0.26)
    result = retarget_right_arm_detailed(positions)
    # where the palm is out of reach (elbow roll beyond 89.5 degrees) pitch and elbow yaw
    # turn at up to 7.4 degrees per frame towards the closest palm: fast, but no jump
    assert not angle_jumps(result.angles, np.deg2rad(10.0)).any()
    inside = ~pepper.outside_limits(angles).any(axis=1)
    assert 0.2 < inside.mean() < 0.8
    assert np.median(result.hand_error[inside]) < 5e-4
    assert result.hand_error[inside].max() < 3e-3
    # clipped only where the human arm leaves the limits (the palm may then still be reached
    # with the shoulder roll inside its limits, the elbow moved)
    limits = pepper.RIGHT_ARM_LIMITS
    clear = ((angles > limits[:, 0] + 0.1) & (angles < limits[:, 1] - 0.1)).all(axis=1)
    assert clear.sum() > 50
    assert not result.at_limit[clear].any()
    outside_roll = angles[:, 1] > limits[1, 1] + 0.05
    assert result.at_limit[outside_roll, 1].mean() > 0.5


def test_frame_by_frame_warm_start_beats_joint_by_joint_clipping():
    angles = _smooth_trajectory()
    positions = arm_positions(angles, 0.3, 0.26)
    target = scaled_arm(positions)[:, 9:]
    clipped = np.linalg.norm(pepper_arm(pepper.clip_to_limits(angles))[:, 9:] - target, axis=1)
    result = retarget_right_arm_detailed(positions)
    assert np.median(result.hand_error) < 0.5 * np.median(clipped)  # 10.8 vs 39.7 mm
    assert (result.hand_error <= clipped + 1e-3).all()


def test_clipped_fractions_per_interaction_and_joint():
    inside = np.array([[0.3, -0.4, 0.2, 0.8]] * 3)
    outside = np.array([[0.3, 0.4, 0.2, 0.8]])  # shoulder roll above its limit
    arm = arm_positions(np.vstack([inside, outside]))
    demo = Demonstration(
        leader=arm, follower=arm, interaction="handshake", split="train", rate_hz=30.0,
        source_id="hs-1", leader_columns=tuple(f"c{i}" for i in range(9)),
        follower_columns=tuple(f"c{i}" for i in range(9)),
    )
    table = clipped_fractions([demo]).set_index("joint")
    assert table.loc["RShoulderRoll", "clipped_fraction"] == pytest.approx(0.25)
    assert table.loc["RShoulderPitch", "clipped_fraction"] == 0.0
    assert table.loc["any", "clipped_fraction"] == pytest.approx(0.25)
    assert (table["n_frames"] == 4).all()
    # the jump from roll -0.4 to the limit is 22.4 degrees, under 30
    assert (table["n_jumps"] == 0).all()
    result = retarget_right_arm_detailed(arm)
    assert table["hand_error_max_mm"].iloc[0] == pytest.approx(1e3 * result.hand_error.max())
    assert table["unreached_fraction"].iloc[0] == pytest.approx(1 - result.reached.mean())
    assert result.reached[:3].all()
    with pytest.raises(ValueError, match="side must be"):
        clipped_fractions([demo], side="robot")


def test_angle_jumps_count_changes_over_the_threshold():
    angles = np.deg2rad([[0, 0, 0, 0], [31, 0, 0, 0], [31, 0, -29, 0], [31, 0, 2, 0]])
    assert angle_jumps(angles).tolist() == [[True, False, False, False],
                                            [False, False, False, False],
                                            [False, False, True, False]]
    with pytest.raises(ValueError, match=r"\(T, 4\)"):
        angle_jumps(np.zeros((3, 3)))


def test_rejects_bad_shapes_and_zero_segments():
    with pytest.raises(ValueError, match=r"\(T, 9\)"):
        retarget_right_arm(np.zeros((4, 6)))
    with pytest.raises(ValueError, match="zero length at frame 0"):
        retarget_right_arm(np.zeros((2, 9)))
    with pytest.raises(ValueError, match=r"\(T, 4\)"):
        arm_positions(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="must be finite"):
        retarget_right_arm(np.full((2, 9), np.nan))
    arm = arm_positions(np.array([[0.3, -0.4, 0.2, 0.8]]))
    with pytest.raises(ValueError, match="elbow_weight must be a positive"):
        retarget_right_arm_detailed(arm, elbow_weight=0.0)
    with pytest.raises(ValueError, match="smoothing_weight must be"):
        retarget_right_arm_detailed(arm, smoothing_weight=-1.0)


def _segment_turn(arm: np.ndarray) -> np.ndarray:
    """Per frame change (T - 1,) of the larger of the upper arm's and the forearm's turns (rad)."""
    shoulder, elbow, wrist = arm[:, 0:3], arm[:, 3:6], arm[:, 6:9]
    turns = []
    for segment in (elbow - shoulder, wrist - elbow):
        unit = segment / np.linalg.norm(segment, axis=1, keepdims=True)
        turns.append(np.arccos(np.clip(np.sum(unit[1:] * unit[:-1], axis=1), -1.0, 1.0)))
    return np.maximum(*turns)


@pytest.mark.slow
def test_real_nuisi_followers_jump_only_where_the_human_arm_does():
    # NuiSI is the source the Pepper trials retarget (experiment=pepper_trials dataset=nuisi)
    dataset = read_nuisi_npz(shared_path("nuisi", "traj_data.npz"))
    errors: dict[str, list[np.ndarray]] = {}
    n_jumps = 0
    for demo in dataset.demos:
        arm = demo.follower[:, :9]
        result = retarget_right_arm_detailed(arm)
        jumps = angle_jumps(result.angles).any(axis=1)
        # the human makes the jump: its own angles (no limits) jump over 30 degrees, or an arm
        # segment turns more than 15 degrees in one frame (over 440 degrees/s at 29.4 Hz)
        human = angle_jumps(retarget_right_arm(arm, clip=False)).any(axis=1)
        human |= _segment_turn(arm) > np.deg2rad(15.0)
        unexplained = np.flatnonzero(jumps & ~human)
        assert unexplained.size == 0, f"{demo.source_id}: jumps at frames {unexplained}"
        n_jumps += int(jumps.sum())
        errors.setdefault(demo.interaction, []).append(result.hand_error)
    assert n_jumps < 57  # main's joint-by-joint copy with clipping made 57
    for interaction in ("handshake", "rocket_fist_bump", "parachute_fist_bump"):
        assert np.median(np.concatenate(errors[interaction])) < 1e-3, interaction
