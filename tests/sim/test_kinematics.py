"""Pepper's kinematics: the published check poses, pybullet == numpy, Jacobian, IK."""

import numpy as np
import pybullet
import pytest

from hsmm_study.data.pepper import REST_POSE, RIGHT_ARM_JOINTS, RIGHT_ARM_LIMITS
from hsmm_study.sim.ik import solve_ik
from hsmm_study.sim.kinematics import (
    PALM_OFFSET,
    arm_points,
    forward_kinematics,
    hand_and_jacobian,
    hand_jacobian,
    palm_position,
)
from hsmm_study.sim.scene import PepperScene

LEFT_JOINTS = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")


@pytest.fixture(scope="module")
def scene():
    with PepperScene() as s:
        yield s


def _random_angles(rng, n):
    return rng.uniform(RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1], size=(n, 4))


@pytest.mark.parametrize(
    ("degrees", "expected"),
    [
        ((51.0, -1.0, 74.0, 52.0), (0.2261, -0.1314, 0.7922)),
        ((90.0, -1.0, 90.0, 1.0), (-0.0265, -0.1709, 0.5536)),
    ],
)
def test_check_poses_within_1mm(scene, degrees, expected):
    angles = np.deg2rad(degrees)
    np.testing.assert_allclose(forward_kinematics(angles), expected, atol=1e-3)
    scene.reset_arm(angles)
    scene.set_joint("RWristYaw", 0.0)
    np.testing.assert_allclose(scene.link_position("r_hand"), expected, atol=1e-3)


def test_palm_centre_is_the_scene_hand_point(scene, rng):
    # the hand point of the metrics: PALM_OFFSET beyond the wrist, pybullet == numpy
    for angles in _random_angles(rng, 10):
        scene.reset_arm(angles)
        scene.set_joint("RWristYaw", 0.0)
        np.testing.assert_allclose(scene.hand_position(), palm_position(angles), atol=1e-6)
        wrist = arm_points(angles)[2]
        assert np.linalg.norm(palm_position(angles) - wrist) == pytest.approx(PALM_OFFSET)
        hand, jac = hand_and_jacobian(angles, point="palm")
        np.testing.assert_allclose(hand, palm_position(angles), atol=1e-12)


def test_rest_pose_constant_is_the_issue_rest_pose():
    np.testing.assert_allclose(np.rad2deg(REST_POSE), [90.0, -1.0, 90.0, 1.0])


def test_pybullet_matches_numpy_on_every_arm_point(scene, rng):
    links = ("RShoulder", "RElbow", "r_wrist", "r_hand")
    for angles in _random_angles(rng, 20):
        scene.reset_arm(angles)
        wrist_yaw = rng.uniform(-1.8, 1.8)
        scene.set_joint("RWristYaw", wrist_yaw)
        expected = arm_points(angles, wrist_yaw=wrist_yaw)
        found = np.array([scene.link_position(name) for name in links])
        np.testing.assert_allclose(found, expected, atol=1e-6)


def test_left_arm_is_the_mirror_image(scene, rng):
    for right in _random_angles(rng, 10):
        left = right * np.array([1.0, -1.0, -1.0, -1.0])
        for name, q in zip(LEFT_JOINTS, left, strict=True):
            scene.set_joint(name, q)
        mirrored = forward_kinematics(right) * np.array([1.0, -1.0, 1.0])
        np.testing.assert_allclose(forward_kinematics(left, side="left"), mirrored, atol=1e-12)
        np.testing.assert_allclose(scene.link_position("l_hand"), mirrored, atol=1e-6)
        # pybullet == numpy on every point of the left arm too
        found = np.array(
            [scene.link_position(n) for n in ("LShoulder", "LElbow", "l_wrist", "l_hand")]
        )
        np.testing.assert_allclose(found, arm_points(left, side="left"), atol=1e-6)


def test_urdf_limits_are_peppers(scene):
    for i, name in enumerate(RIGHT_ARM_JOINTS):
        info = pybullet.getJointInfo(
            scene.robot, scene.joint_index[name], physicsClientId=scene.client
        )
        np.testing.assert_allclose(info[8:10], RIGHT_ARM_LIMITS[i], atol=1e-9)
    for i, name in enumerate(LEFT_JOINTS):
        info = pybullet.getJointInfo(
            scene.robot, scene.joint_index[name], physicsClientId=scene.client
        )
        expected = RIGHT_ARM_LIMITS[i] if i in (0, 2) else -RIGHT_ARM_LIMITS[i][::-1]
        np.testing.assert_allclose(info[8:10], expected, atol=1e-9)


def test_jacobians_match_finite_differences(rng):
    eps = 1e-6
    for q in _random_angles(rng, 10):
        numeric = np.stack(
            [
                (forward_kinematics(q + eps * e) - forward_kinematics(q - eps * e)) / (2 * eps)
                for e in np.eye(4)
            ],
            axis=1,
        )
        np.testing.assert_allclose(hand_jacobian(q), numeric, atol=1e-8)
        hand, jac = hand_and_jacobian(q)
        np.testing.assert_allclose(hand, forward_kinematics(q), atol=1e-12)
        np.testing.assert_allclose(jac, numeric, atol=1e-8)


def test_batched_forward_kinematics_matches_single(rng):
    q = _random_angles(rng, 6).reshape(2, 3, 4)
    batched = forward_kinematics(q)
    assert batched.shape == (2, 3, 3)
    np.testing.assert_allclose(batched[1, 2], forward_kinematics(q[1, 2]))


def test_bad_angle_shape_is_a_value_error():
    with pytest.raises(ValueError, match="last axis of 4"):
        forward_kinematics(np.zeros(3))


def test_ik_reaches_reachable_targets_near_the_reference(rng):
    lower, upper = RIGHT_ARM_LIMITS[:, 0] + 0.3, RIGHT_ARM_LIMITS[:, 1] - 0.3
    for _ in range(10):
        q_goal = rng.uniform(lower, upper)
        target = palm_position(q_goal)
        q_ref = np.clip(q_goal + rng.normal(0.0, 0.15, 4), *RIGHT_ARM_LIMITS.T)
        result = solve_ik(target, q_ref, posture_weight=1e-6, n_iter=100)
        assert result.error < 2e-3
        assert np.all(result.angles >= RIGHT_ARM_LIMITS[:, 0])
        assert np.all(result.angles <= RIGHT_ARM_LIMITS[:, 1])


def test_ik_keeps_the_reference_when_it_already_reaches():
    q = np.deg2rad([51.0, -10.0, 74.0, 52.0])
    result = solve_ik(palm_position(q), q)
    np.testing.assert_allclose(result.angles, q, atol=1e-9)
    assert result.error < 1e-9


def test_ik_out_of_reach_gets_closer_and_stays_in_limits():
    q_ref = np.deg2rad([51.0, -10.0, 74.0, 52.0])
    target = np.array([1.2, -0.15, 0.9])
    result = solve_ik(target, q_ref)
    assert result.error < np.linalg.norm(target - palm_position(q_ref))
    # Pepper's arm (shoulder to palm centre) is shorter than the distance to the target
    shoulder = arm_points(q_ref)[0]
    assert result.error >= np.linalg.norm(target - shoulder) - 0.41
    assert np.all(
        (result.angles >= RIGHT_ARM_LIMITS[:, 0]) & (result.angles <= RIGHT_ARM_LIMITS[:, 1])
    )


def test_ik_rejects_bad_input():
    with pytest.raises(ValueError, match="target"):
        solve_ik([0.0, 0.0], REST_POSE)
    with pytest.raises(ValueError, match="damping"):
        solve_ik([0.2, -0.1, 0.8], REST_POSE, damping=0.0, posture_weight=0.0)


def test_ik_step_solve_is_lapacks_dgesv(rng):
    """The IK's compiled 4 x 4 solve calls LAPACK's dgesv (as np.linalg.solve does) through
    its symbol: the same bits as scipy's dgesv, on the IK's symmetric systems, on ones with
    a frozen joint (its row and column of the identity) and on unsymmetric ones (the matrix
    goes in column-major order); a non-finite or singular system is refused."""
    from scipy.linalg.lapack import dgesv

    from hsmm_study.sim.ik import _solve_4x4

    sizes, pivots = np.empty(4, dtype=np.int32), np.empty(4, dtype=np.int32)
    for frozen in (None, 0, 2, 3, "unsymmetric"):
        for _ in range(50):
            jac = rng.normal(size=(3, 4))
            system = jac.T @ jac + 1e-3 * np.eye(4)
            if frozen == "unsymmetric":
                system = rng.normal(size=(4, 4)) + 4.0 * np.eye(4)
            rhs = rng.normal(size=4)
            if isinstance(frozen, int):
                system[frozen, :] = system[:, frozen] = 0.0
                system[frozen, frozen] = 1.0
                rhs[frozen] = 0.0
            column_major, step = np.ascontiguousarray(system.T), rhs.copy()
            _solve_4x4(column_major, step, sizes, pivots)
            _, _, expected, info = dgesv(system, rhs)
            assert info == 0
            assert step.tobytes() == expected.tobytes()
            np.testing.assert_allclose(system @ step, rhs, atol=1e-10)
    with pytest.raises(np.linalg.LinAlgError, match="infs or NaNs"):
        _solve_4x4(np.full((4, 4), np.nan), np.ones(4), sizes, pivots)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        _solve_4x4(np.zeros((4, 4)), np.ones(4), sizes, pivots)


def test_compiled_hand_products_are_blas_called_as_numbas_matmul(rng):
    """The compiled chain's products call BLAS by symbol (``sim/_blas``) with the arguments
    numba's ``@`` passes for C-ordered operands: ``f @ r`` is dgemm of r and f read
    column-major, ``f @ v`` dgemv("t") of f; the hand is then the same bits as those products
    by scipy's own dgemm and dgemv (the same Fortran routines) on the same memory."""
    from scipy.linalg.blas import dgemm, dgemv

    from hsmm_study.sim.kinematics import (
        _PALM_REACH,
        _REACH,
        _SHOULDER_WORLD,
        ELBOW_OFFSET,
        ELBOW_PITCH,
    )

    def rot(axis, angle):
        c, s = np.cos(angle), np.sin(angle)
        out = np.zeros((3, 3))
        i, j = (axis + 1) % 3, (axis + 2) % 3
        out[axis, axis] = 1.0
        out[i, i] = out[j, j] = c
        out[i, j], out[j, i] = -s, s
        return out

    def matmul(f, r):  # numba's f @ r: dgemm("n", "n", A=r, B=f) on the row-major memory
        return dgemm(1.0, r.T, f.T).T

    def matvec(f, v):  # numba's f @ v: dgemv("t", A=f) on the row-major memory
        return dgemv(1.0, f.T, v, trans=1)

    angles = np.vstack([_random_angles(rng, 50), RIGHT_ARM_LIMITS.T, [[0.0, 0.0, 0.0, 0.0]]])
    for q in angles:
        r1 = rot(1, q[0])
        r2 = matmul(r1, rot(2, q[1]))
        r4 = matmul(matmul(matmul(r2, rot(1, ELBOW_PITCH)), rot(0, q[2])), rot(2, q[3]))
        for point, reach in (("hand", _REACH), ("palm", _PALM_REACH)):
            elbow = _SHOULDER_WORLD + matvec(r2, ELBOW_OFFSET)
            hand, _ = hand_and_jacobian(q, point=point)
            assert hand.tobytes() == (elbow + matvec(r4, reach)).tobytes()
