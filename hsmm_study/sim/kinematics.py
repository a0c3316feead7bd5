"""Pure-numpy forward kinematics and hand Jacobian of Pepper's arms.

The same chain as ``pepper.urdf`` (a test checks that pybullet agrees): metres, radians,
fixed-axis rpy, world frame on the floor under the torso, Pepper facing +x, right arm at -y.
Angles are ordered as :data:`hsmm_study.data.pepper.RIGHT_ARM_JOINTS` (shoulder pitch,
shoulder roll, elbow yaw, elbow roll); the wrist yaw is a separate argument (0 by default).
"""

from typing import NamedTuple

import numba
import numpy as np

# The chain's constants live in hsmm_study.data.pepper (the retargeting uses them too).
from hsmm_study.data.pepper import (  # re-exported
    ELBOW_OFFSET,
    ELBOW_PITCH,
    HAND_OFFSET,
    PALM_OFFSET,
    SHOULDER_OFFSET,
    TORSO_HEIGHT,
    WRIST_OFFSET,
)
from hsmm_study.sim._blas import ALPHA, BETA, INC, THREE, N, T, dgemm, dgemv

__all__ = [
    "ARM_POINTS",
    "ELBOW_OFFSET",
    "ELBOW_PITCH",
    "HAND_OFFSET",
    "PALM_OFFSET",
    "SHOULDER_OFFSET",
    "TORSO_HEIGHT",
    "WRIST_OFFSET",
    "arm_chain",
    "arm_points",
    "forward_kinematics",
    "hand_and_jacobian",
    "hand_jacobian",
    "palm_position",
]
#: Names of the points returned by :func:`arm_points`.
ARM_POINTS = ("shoulder", "elbow", "wrist", "hand")

_SIDES = ("right", "left")


class ArmChain(NamedTuple):
    """Joint origins and world joint axes of one arm, batched over leading dims."""

    origins: np.ndarray  # (..., 5, 3): shoulder pitch, shoulder roll, elbow yaw, elbow roll, wrist
    axes: np.ndarray  # (..., 5, 3): unit rotation axes in the world frame
    hand: np.ndarray  # (..., 3): the hand frame's origin


def _rotation(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about the unit axis ``axis`` (0=x, 1=y, 2=z)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def _check_side(side: str) -> float:
    if side not in _SIDES:
        raise ValueError(f"side must be one of {_SIDES}, found {side!r}")
    return 1.0 if side == "right" else -1.0


def _check_angles(angles) -> np.ndarray:
    angles = np.asarray(angles, dtype=float)
    if angles.ndim == 0 or angles.shape[-1] != 4:
        raise ValueError(
            f"expected arm angles with a last axis of 4 (shoulder pitch, shoulder roll, "
            f"elbow yaw, elbow roll), found shape {angles.shape}"
        )
    return angles


def arm_chain(angles, side: str = "right", wrist_yaw=0.0) -> ArmChain:
    """Joint origins, world joint axes and hand position for arm angles (..., 4).

    The left arm is the mirror image (joint origins with y negated, same axes), so the
    left arm at (pitch, -roll, -yaw, -elbow roll) mirrors the right arm at
    (pitch, roll, yaw, elbow roll).
    """
    mirror = _check_side(side)
    angles = _check_angles(angles)
    batch = angles.shape[:-1]
    flip = np.array([1.0, mirror, 1.0])
    rot = np.broadcast_to(np.eye(3), batch + (3, 3))
    pos = np.broadcast_to(np.array([0.0, 0.0, TORSO_HEIGHT]), batch + (3,))
    origins, axes = [], []

    def advance(offset, fixed_rotation=None):
        nonlocal rot, pos
        pos = pos + np.einsum("...ij,j->...i", rot, offset * flip)
        if fixed_rotation is not None:
            rot = rot @ fixed_rotation

    def revolute(axis, angle):
        nonlocal rot
        origins.append(pos)
        axes.append(rot[..., :, axis])
        rot = rot @ _rotation(axis, angle)

    advance(SHOULDER_OFFSET)
    revolute(1, angles[..., 0])
    revolute(2, angles[..., 1])
    advance(ELBOW_OFFSET, _rotation(1, np.float64(ELBOW_PITCH)))
    revolute(0, angles[..., 2])
    revolute(2, angles[..., 3])
    advance(WRIST_OFFSET)
    revolute(0, np.broadcast_to(np.asarray(wrist_yaw, dtype=float), batch))
    hand = pos + np.einsum("...ij,j->...i", rot, HAND_OFFSET * flip)
    return ArmChain(origins=np.stack(origins, axis=-2), axes=np.stack(axes, axis=-2), hand=hand)


def forward_kinematics(angles, side: str = "right", wrist_yaw=0.0) -> np.ndarray:
    """World position (..., 3) of the hand frame for arm angles (..., 4)."""
    return arm_chain(angles, side, wrist_yaw).hand


def palm_position(angles, side: str = "right", wrist_yaw=0.0) -> np.ndarray:
    """World position (..., 3) of the palm centre, :data:`PALM_OFFSET` beyond the wrist along
    the forearm (the hand point of every contact metric and the IK's target point)."""
    chain = arm_chain(angles, side, wrist_yaw)
    wrist = chain.origins[..., 4, :]
    direction = (chain.hand - wrist) / np.linalg.norm(HAND_OFFSET)
    return wrist + PALM_OFFSET * direction


def arm_points(angles, side: str = "right", wrist_yaw=0.0) -> np.ndarray:
    """World positions (..., 4, 3) of shoulder, elbow, wrist and hand (:data:`ARM_POINTS`)."""
    chain = arm_chain(angles, side, wrist_yaw)
    return np.concatenate([chain.origins[..., [0, 2, 4], :], chain.hand[..., None, :]], axis=-2)


def hand_jacobian(angles, side: str = "right", wrist_yaw=0.0) -> np.ndarray:
    """Jacobian (..., 3, 4) of the hand position with respect to the four arm angles."""
    chain = arm_chain(angles, side, wrist_yaw)
    lever = chain.hand[..., None, :] - chain.origins[..., :4, :]
    columns = np.cross(chain.axes[..., :4, :], lever)  # (..., 4, 3)
    return np.swapaxes(columns, -1, -2)


#: The axes (0=x, 1=y, 2=z) of the chain's rotations: Ry(q0), Rz(q1), Ry(elbow pitch),
#: Rx(q2), Rz(q3).
_CHAIN_AXES = np.array([1, 2, 1, 0, 2])


@numba.njit(cache=True)
def _hand_and_jacobian(q, shoulder, elbow, reach, elbow_pitch):  # pragma: no cover - compiled
    # The products are BLAS's, as numpy's are: dgemm and dgemv called with the arguments
    # numba's ``@`` passes for C-ordered operands (``r @ m`` is dgemm("n", "n") of m and r,
    # ``r @ v`` dgemv("t") of r); the rest is scalar loops (quick to compile).
    c0, s0 = np.cos(q[0]), np.sin(q[0])
    c1, s1 = np.cos(q[1]), np.sin(q[1])
    c2, s2 = np.cos(q[2]), np.sin(q[2])
    c3, s3 = np.cos(q[3]), np.sin(q[3])
    ce, se = np.cos(elbow_pitch), np.sin(elbow_pitch)
    # rows 3n..3n+2: the rotations Ry(q0), Rz(q1), Ry(elbow pitch), Rx(q2), Rz(q3) (n < 5);
    # rows 12 + 3n: the frames r2, r2e, r3, r4 (n = 1..4) after them (r1 is rotation 0)
    mats = np.zeros((27, 3))
    for n in range(5):
        axis = _CHAIN_AXES[n]
        i, j = (axis + 1) % 3, (axis + 2) % 3
        c, s = (c0, c1, ce, c2, c3)[n], (s0, s1, se, s2, s3)[n]
        mats[3 * n + axis, axis] = 1.0
        mats[3 * n + i, i] = c
        mats[3 * n + j, j] = c
        mats[3 * n + i, j] = -s
        mats[3 * n + j, i] = s
    for n in range(1, 5):  # frame n = frame n - 1 @ rotation n
        dgemm(N.ctypes, N.ctypes, THREE.ctypes, THREE.ctypes, THREE.ctypes, ALPHA.ctypes,
              mats[3 * n:].ctypes, THREE.ctypes, mats[(0 if n == 1 else 9 + 3 * n):].ctypes,
              THREE.ctypes, BETA.ctypes, mats[12 + 3 * n:].ctypes, THREE.ctypes)
    to_elbow = np.empty(3)
    to_hand = np.empty(3)
    dgemv(T.ctypes, THREE.ctypes, THREE.ctypes, ALPHA.ctypes, mats[15:].ctypes, THREE.ctypes,
          elbow.ctypes, INC.ctypes, BETA.ctypes, to_elbow.ctypes, INC.ctypes)
    dgemv(T.ctypes, THREE.ctypes, THREE.ctypes, ALPHA.ctypes, mats[24:].ctypes, THREE.ctypes,
          reach.ctypes, INC.ctypes, BETA.ctypes, to_hand.ctypes, INC.ctypes)
    p2 = np.empty(3)
    hand = np.empty(3)
    axes = np.empty((4, 3))
    for k in range(3):
        p2[k] = shoulder[k] + to_elbow[k]
        hand[k] = p2[k] + to_hand[k]
        axes[0, k] = 1.0 if k == 1 else 0.0
        axes[1, k] = mats[k, 2]  # r1's column 2
        axes[2, k] = mats[18 + k, 0]  # r2e's column 0
        axes[3, k] = mats[21 + k, 2]  # r3's column 2
    jac = np.empty((3, 4))
    lever = np.empty(3)
    for i in range(4):
        for k in range(3):
            lever[k] = hand[k] - (shoulder[k] if i < 2 else p2[k])
        a = axes[i]
        jac[0, i] = a[1] * lever[2] - a[2] * lever[1]
        jac[1, i] = a[2] * lever[0] - a[0] * lever[2]
        jac[2, i] = a[0] * lever[1] - a[1] * lever[0]
    return hand, jac


_SHOULDER_WORLD = SHOULDER_OFFSET + np.array([0.0, 0.0, TORSO_HEIGHT])
_REACH = WRIST_OFFSET + HAND_OFFSET
#: The palm centre in the forearm frame (the IK's target point).
_PALM_REACH = WRIST_OFFSET + np.array([PALM_OFFSET, 0.0, 0.0])
_POINTS = {"hand": _REACH, "palm": _PALM_REACH}
for _a in (_SHOULDER_WORLD, _REACH, _PALM_REACH):
    # read-only as the chain's other constants: one array type, so one compiled product
    _a.setflags(write=False)


def hand_and_jacobian(angles, point: str = "hand") -> tuple[np.ndarray, np.ndarray]:
    """Right hand position (3,) and Jacobian (3, 4) for one set of angles (4,), compiled.

    The same numbers as :func:`forward_kinematics` and :func:`hand_jacobian` (wrist yaw does
    not move the hand frame, which lies on the wrist-yaw axis), about 100x faster for one pose.
    ``point="palm"`` gives the palm centre (:func:`palm_position`) instead of the hand frame.
    """
    q = _check_angles(angles)
    if q.shape != (4,):
        raise ValueError(f"expected one set of 4 angles, found shape {q.shape}")
    if point not in _POINTS:
        raise ValueError(f"point must be one of {sorted(_POINTS)}, found {point!r}")
    return _hand_and_jacobian(q, _SHOULDER_WORLD, ELBOW_OFFSET, _POINTS[point], ELBOW_PITCH)
