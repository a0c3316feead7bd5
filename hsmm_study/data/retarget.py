"""Pepper right-arm angles from shoulder, elbow and wrist positions (geometric method).

Frame convention: the NuiSI body frame of the person being retargeted, x forward,
y to the person's left, z up (metres). The arm model, shared by :func:`arm_positions`
(forward) and :func:`retarget_right_arm` (inverse):

- upper arm direction ``u = (cos p cos r, sin r, -sin p cos r)`` for shoulder pitch ``p``
  and shoulder roll ``r`` (pitch 0 = arm straight forward, +pi/2 = arm down; negative roll
  moves the right arm outwards, to -y);
- with the upper-arm frame ``e1 = u``, ``e2 = Ry(p) Rz(r) y``, ``e3 = Ry(p) Rz(r) z``, the
  forearm direction is ``f = cos(er) e1 + sin(er) (cos(ey) e2 + sin(ey) e3)``: elbow roll
  ``er`` is the angle between upper arm and forearm, elbow yaw ``ey`` the forearm's
  rotation about the upper arm (at the rest pose, ey = pi/2 bends the forearm forwards).

The inverse is unique for shoulder roll in (-pi/2, pi/2) and elbow roll in (0, pi); elbow
yaw is undefined for a straight arm (elbow roll 0), where it is returned as given by
``atan2`` of near-zero values, and clipping to Pepper's limits follows.
"""

from __future__ import annotations

import numpy as np

from hsmm_study.data import pepper

_EPS = 1e-12


def _upper_arm_frame(pitch: np.ndarray, roll: np.ndarray) -> tuple[np.ndarray, ...]:
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    e1 = np.stack([cp * cr, sr, -sp * cr], axis=-1)
    e2 = np.stack([-cp * sr, cr, sp * sr], axis=-1)
    e3 = np.stack([sp, np.zeros_like(sp), cp], axis=-1)
    return e1, e2, e3


def arm_positions(
    angles: np.ndarray,
    upper_arm_length: float = 0.29,
    forearm_length: float = 0.27,
    shoulder: np.ndarray | None = None,
) -> np.ndarray:
    """Forward model: angles (T, 4) in ``pepper.RIGHT_ARM_JOINTS`` order -> (T, 9) positions.

    Returns shoulder, elbow and wrist xyz per frame; ``shoulder`` (3,) or (T, 3) defaults to
    the origin.
    """
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    if angles.shape[-1] != 4:
        raise ValueError(f"expected angles of shape (T, 4), found {angles.shape}")
    if upper_arm_length <= 0 or forearm_length <= 0:
        raise ValueError(
            f"segment lengths must be positive, found upper_arm_length={upper_arm_length}, "
            f"forearm_length={forearm_length}"
        )
    pitch, roll, elbow_yaw, elbow_roll = np.moveaxis(angles, -1, 0)
    e1, e2, e3 = _upper_arm_frame(pitch, roll)
    forearm = np.cos(elbow_roll)[:, None] * e1 + np.sin(elbow_roll)[:, None] * (
        np.cos(elbow_yaw)[:, None] * e2 + np.sin(elbow_yaw)[:, None] * e3
    )
    origin = (
        np.zeros((len(angles), 3))
        if shoulder is None
        else np.broadcast_to(np.asarray(shoulder, dtype=float), (len(angles), 3))
    )
    elbow = origin + upper_arm_length * e1
    wrist = elbow + forearm_length * forearm
    return np.hstack([origin, elbow, wrist])


def retarget_right_arm(positions: np.ndarray, clip: bool = True) -> np.ndarray:
    """Pepper right-arm angles (T, 4) from shoulder, elbow, wrist positions (T, 9).

    Angles are in ``pepper.RIGHT_ARM_JOINTS`` order, clipped with
    :func:`pepper.clip_to_limits` unless ``clip=False``.
    """
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    if positions.ndim != 2 or positions.shape[1] != 9:
        raise ValueError(
            f"expected shoulder, elbow, wrist positions of shape (T, 9), found {positions.shape}"
        )
    shoulder, elbow, wrist = positions[:, 0:3], positions[:, 3:6], positions[:, 6:9]
    upper = elbow - shoulder
    fore = wrist - elbow
    upper_len = np.linalg.norm(upper, axis=1)
    fore_len = np.linalg.norm(fore, axis=1)
    degenerate = (upper_len < _EPS) | (fore_len < _EPS)
    if degenerate.any():
        row = int(np.flatnonzero(degenerate)[0])
        raise ValueError(
            f"arm segment of zero length at frame {row}: shoulder {shoulder[row].tolist()}, "
            f"elbow {elbow[row].tolist()}, wrist {wrist[row].tolist()}"
        )
    u = upper / upper_len[:, None]
    f = fore / fore_len[:, None]
    roll = np.arcsin(np.clip(u[:, 1], -1.0, 1.0))
    pitch = np.arctan2(-u[:, 2], u[:, 0])
    _, e2, e3 = _upper_arm_frame(pitch, roll)
    elbow_roll = np.arccos(np.clip(np.sum(u * f, axis=1), -1.0, 1.0))
    elbow_yaw = np.arctan2(np.sum(f * e3, axis=1), np.sum(f * e2, axis=1))
    angles = np.stack([pitch, roll, elbow_yaw, elbow_roll], axis=1)
    return pepper.clip_to_limits(angles) if clip else angles
