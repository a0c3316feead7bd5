import numpy as np
import pytest

from hsmm_study.data import pepper
from hsmm_study.data.core import Demonstration
from hsmm_study.data.retarget import arm_positions, clipped_fractions, retarget_right_arm
from hsmm_study.sim.kinematics import arm_points, forward_kinematics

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
    back = retarget_right_arm(points)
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
    back = retarget_right_arm(arm_points(angles)[:, :3].reshape(-1, 9))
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
    np.testing.assert_allclose(retarget_right_arm(positions), angles, atol=1e-9)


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


def test_angles_outside_limits_are_clipped(rng):
    angles = np.array([[0.3, 0.4, 0.2, 0.8]])  # shoulder roll 0.4 is above its limit
    raw = retarget_right_arm(arm_positions(angles), clip=False)
    np.testing.assert_allclose(raw, angles, atol=1e-9)
    clipped = retarget_right_arm(arm_positions(angles))
    assert clipped[0, 1] == pepper.RIGHT_ARM_LIMITS[1, 1]
    np.testing.assert_allclose(clipped, pepper.clip_to_limits(angles), atol=1e-9)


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
    with pytest.raises(ValueError, match="side must be"):
        clipped_fractions([demo], side="robot")


def test_rejects_bad_shapes_and_zero_segments():
    with pytest.raises(ValueError, match=r"\(T, 9\)"):
        retarget_right_arm(np.zeros((4, 6)))
    with pytest.raises(ValueError, match="zero length at frame 0"):
        retarget_right_arm(np.zeros((2, 9)))
    with pytest.raises(ValueError, match=r"\(T, 4\)"):
        arm_positions(np.zeros((3, 3)))
