import numpy as np
import pytest

from hsmm_study.data import pepper
from hsmm_study.data.retarget import arm_positions, retarget_right_arm


def random_angles(rng, n, margin=0.1):
    limits = pepper.RIGHT_ARM_LIMITS
    return rng.uniform(limits[:, 0] + margin, limits[:, 1] - margin, size=(n, 4))


def test_forward_then_inverse_recovers_angles_inside_limits(rng):
    angles = random_angles(rng, 500)
    positions = arm_positions(angles, 0.3, 0.25, shoulder=rng.normal(size=3))
    np.testing.assert_allclose(retarget_right_arm(positions), angles, atol=1e-9)


def test_segment_lengths_are_kept(rng):
    positions = arm_positions(random_angles(rng, 50), 0.31, 0.24)
    upper = np.linalg.norm(positions[:, 3:6] - positions[:, 0:3], axis=1)
    fore = np.linalg.norm(positions[:, 6:9] - positions[:, 3:6], axis=1)
    np.testing.assert_allclose(upper, 0.31, atol=1e-12)
    np.testing.assert_allclose(fore, 0.24, atol=1e-12)


def test_frame_convention_arm_down_and_forward():
    # pitch pi/2 points the upper arm down (-z); elbow roll pi/2 with yaw pi/2 points the
    # forearm forward (+x), the NuiSI body frame being x forward, y left, z up.
    positions = arm_positions([[np.pi / 2, 0.0, np.pi / 2, np.pi / 2]], 1.0, 1.0)
    np.testing.assert_allclose(positions[0, 3:6], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(positions[0, 6:9] - positions[0, 3:6], [1, 0, 0], atol=1e-12)
    # negative shoulder roll moves the right arm outwards, to -y
    side = arm_positions([[0.0, -1.0, 0.0, 0.5]])
    assert side[0, 4] < 0


def test_angles_outside_limits_are_clipped(rng):
    angles = np.array([[0.3, 0.4, 0.2, 0.8]])  # shoulder roll 0.4 is above its limit
    raw = retarget_right_arm(arm_positions(angles), clip=False)
    np.testing.assert_allclose(raw, angles, atol=1e-9)
    clipped = retarget_right_arm(arm_positions(angles))
    assert clipped[0, 1] == pepper.RIGHT_ARM_LIMITS[1, 1]
    np.testing.assert_allclose(clipped, pepper.clip_to_limits(angles), atol=1e-9)


def test_rejects_bad_shapes_and_zero_segments():
    with pytest.raises(ValueError, match=r"\(T, 9\)"):
        retarget_right_arm(np.zeros((4, 6)))
    with pytest.raises(ValueError, match="zero length at frame 0"):
        retarget_right_arm(np.zeros((2, 9)))
    with pytest.raises(ValueError, match=r"\(T, 4\)"):
        arm_positions(np.zeros((3, 3)))
