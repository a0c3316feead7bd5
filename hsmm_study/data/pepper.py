"""Pepper's right-arm joints: names, limits and reference poses (radians).

The one place for these constants: retargeting clips to them, the URDF and the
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


def clip_to_limits(angles: np.ndarray) -> np.ndarray:
    """Clip right-arm angles (..., 4) to ``RIGHT_ARM_LIMITS``."""
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1] != len(RIGHT_ARM_JOINTS):
        raise ValueError(
            f"expected the last axis to hold {len(RIGHT_ARM_JOINTS)} right-arm angles "
            f"{RIGHT_ARM_JOINTS}, found shape {angles.shape}"
        )
    return np.clip(angles, RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1])
