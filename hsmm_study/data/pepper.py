"""Pepper's right-arm joints: names, limits and reference poses (radians).

The one place for these constants: the retargeting's bounds and chain, the URDF and the
controllers read them. Values from Pepper's published kinematics.
"""

import numpy as np

RIGHT_ARM_JOINTS = ("RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll")

#: (lower, upper) per joint of ``RIGHT_ARM_JOINTS``.
RIGHT_ARM_LIMITS = np.array(
    [
        [-2.08567, 2.08567],
        [-1.56207, -0.00873],
        [-2.08567, 2.08567],
        [0.00873, 1.56207],
    ]
)
RIGHT_ARM_LIMITS.setflags(write=False)

#: The rest pose of the hard-coded controller: (90, -1, 90, 1) degrees.
REST_POSE = np.deg2rad([90.0, -1.0, 90.0, 1.0])
REST_POSE.setflags(write=False)


#: Pepper's right-arm kinematic chain (metres, radians; the same numbers as ``pepper.urdf``,
#: used by :mod:`hsmm_study.sim.kinematics` and by the retargeting):
#: height of the torso frame above the floor,
TORSO_HEIGHT = 0.82
#: the shoulder-pitch joint origin in the torso frame,
SHOULDER_OFFSET = np.array([-0.057, -0.14974, 0.08682])
#: the elbow-yaw joint origin in the bicep frame and the fixed pitch of the elbow frame,
ELBOW_OFFSET = np.array([0.1812, -0.015, 0.00013])
ELBOW_PITCH = -0.157079
#: the wrist-yaw joint origin in the forearm frame,
WRIST_OFFSET = np.array([0.15, 0.0, 0.0])
#: the URDF's hand frame beyond the wrist,
HAND_OFFSET = np.array([0.025, 0.0, 0.0])
#: and the palm centre beyond the wrist-yaw joint along the forearm (the hand point of every
#: contact metric): the URDF's hand frame (0.025 m) is at the base of the palm; qibullet's
#: palm frame lies 4-5 cm beyond it, so the palm centre is taken 0.07 m beyond the wrist.
PALM_OFFSET = 0.07
for _a in (SHOULDER_OFFSET, ELBOW_OFFSET, WRIST_OFFSET, HAND_OFFSET):
    _a.setflags(write=False)


def outside_limits(angles: np.ndarray, atol: float = 1e-9) -> np.ndarray:
    """Boolean (..., 4): which right-arm angles lie more than ``atol`` outside the limits."""
    angles = np.asarray(angles, dtype=float)
    return (angles < RIGHT_ARM_LIMITS[:, 0] - atol) | (angles > RIGHT_ARM_LIMITS[:, 1] + atol)


def clip_to_limits(angles: np.ndarray) -> np.ndarray:
    """Clip right-arm angles (..., 4) to ``RIGHT_ARM_LIMITS``."""
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1] != len(RIGHT_ARM_JOINTS):
        raise ValueError(
            f"expected the last axis to hold {len(RIGHT_ARM_JOINTS)} right-arm angles "
            f"{RIGHT_ARM_JOINTS}, found shape {angles.shape}"
        )
    return np.clip(angles, RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1])
