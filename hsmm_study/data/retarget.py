"""Pepper right-arm angles from shoulder, elbow and wrist positions, inverting Pepper's own arm.

Frame convention: the body frame of the arm being retargeted, x forward, y to its left,
z up (metres): the NuiSI body frame of a person, or Pepper's torso frame. The arm model is
Pepper's kinematic chain (:mod:`hsmm_study.data.pepper`; the same numbers as ``pepper.urdf``
and :mod:`hsmm_study.sim.kinematics`), with its segments scaled to the arm's lengths:

- the elbow (the elbow-yaw joint) lies along ``u = Ry(p) Rz(r) ELBOW_OFFSET / |ELBOW_OFFSET|``
  from the shoulder (shoulder pitch ``p``, shoulder roll ``r``; the URDF's 15 mm elbow offset
  and its small z offset are part of that direction);
- the wrist lies along ``f = Ry(p) Rz(r) Ry(ELBOW_PITCH) Rx(ey) Rz(er) x`` from the elbow
  (elbow yaw ``ey``, elbow roll ``er``; the fixed -9 degree elbow pitch included).

:func:`retarget_right_arm` inverts that exactly: on Pepper's own arm points
(``kinematics.arm_points``) angles -> points -> angles -> hand comes back to rounding error,
except at the singular poses (a straight elbow, where elbow yaw does not move the wrist, and
the upper arm along the shoulder-pitch axis, shoulder roll near -85 degrees, where pitch does
not move the elbow). Of the two exact solutions the one inside Pepper's limits is taken.
Angles outside the limits are clipped (``clip=True``); :func:`clipped_fractions` counts how
often that happens.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.data import pepper

_EPS = 1e-12
_UPPER = pepper.ELBOW_OFFSET / np.linalg.norm(pepper.ELBOW_OFFSET)
# the roll that the elbow offset's own direction adds: Rz(r) applied to _UPPER has its
# xy-part at angle r + _UPPER_ANGLE
_UPPER_XY = float(np.hypot(_UPPER[0], _UPPER[1]))
_UPPER_ANGLE = float(np.arctan2(_UPPER[1], _UPPER[0]))


def _rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    rows = [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)]
    return np.stack(rows, -2)


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    rows = [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)]
    return np.stack(rows, -2)


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    rows = [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)]
    return np.stack(rows, -2)


def _elbow_frame(pitch, roll):
    """Rotation (T, 3, 3) of the elbow-yaw joint's frame: Ry(p) Rz(r) Ry(ELBOW_PITCH)."""
    fixed = _rot_y(np.full_like(pitch, pepper.ELBOW_PITCH))
    return _rot_y(pitch) @ _rot_z(roll) @ fixed


def _arm_points(shoulder, upper, forearm, upper_arm_length, forearm_length) -> np.ndarray:
    """Shoulder, elbow and wrist (T, 9) from the unit upper-arm and forearm directions
    (T, 3); ``shoulder`` (3,) or (T, 3), None for the origin."""
    n = len(upper)
    origin = (np.zeros((n, 3)) if shoulder is None
              else np.broadcast_to(np.asarray(shoulder, dtype=float), (n, 3)))
    elbow = origin + upper_arm_length * upper
    return np.hstack([origin, elbow, elbow + forearm_length * forearm])


def _checked_arm(angles, upper_arm_length: float, forearm_length: float) -> np.ndarray:
    """``angles`` as (T, 4) floats, after checking them and the segment lengths."""
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    if angles.ndim != 2 or angles.shape[-1] != 4:
        raise ValueError(f"expected angles of shape (T, 4), found {angles.shape}")
    if upper_arm_length <= 0 or forearm_length <= 0:
        raise ValueError(
            f"segment lengths must be positive, found upper_arm_length={upper_arm_length}, "
            f"forearm_length={forearm_length}"
        )
    return angles


def arm_positions(
    angles: np.ndarray,
    upper_arm_length: float = 0.29,
    forearm_length: float = 0.27,
    shoulder: np.ndarray | None = None,
) -> np.ndarray:
    """Forward model: angles (T, 4) in ``pepper.RIGHT_ARM_JOINTS`` order -> (T, 9) positions.

    Shoulder, elbow and wrist xyz per frame on Pepper's chain with the segments scaled to
    ``upper_arm_length`` (shoulder to elbow) and ``forearm_length`` (elbow to wrist);
    ``shoulder`` (3,) or (T, 3) defaults to the origin. With Pepper's own lengths
    (``|ELBOW_OFFSET|``, ``|WRIST_OFFSET|``) these are ``kinematics.arm_points`` relative to
    the shoulder.
    """
    angles = _checked_arm(angles, upper_arm_length, forearm_length)
    pitch, roll, elbow_yaw, elbow_roll = np.moveaxis(angles, -1, 0)
    upper = np.einsum("tij,j->ti", _rot_y(pitch) @ _rot_z(roll), _UPPER)
    frame = _elbow_frame(pitch, roll) @ _rot_x(elbow_yaw) @ _rot_z(elbow_roll)
    forearm = frame[:, :, 0]
    return _arm_points(shoulder, upper, forearm, upper_arm_length, forearm_length)


def two_segment_arm_positions(
    angles: np.ndarray,
    upper_arm_length: float = 0.29,
    forearm_length: float = 0.27,
    shoulder: np.ndarray | None = None,
) -> np.ndarray:
    """A plain two-segment arm (T, 9) for the synthetic generator's human bodies.

    Upper arm along ``(cos p cos r, sin r, -sin p cos r)``; forearm at angle ``er`` from it,
    turned by ``ey`` about it. No elbow offset and no fixed elbow pitch, so it is not Pepper's
    chain: :func:`retarget_right_arm` of these points gives angles a few degrees off those
    given (the synthetic data was defined with this model and stays as it was).
    """
    angles = _checked_arm(angles, upper_arm_length, forearm_length)
    pitch, roll, elbow_yaw, elbow_roll = np.moveaxis(angles, -1, 0)
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    e1 = np.stack([cp * cr, sr, -sp * cr], axis=-1)
    e2 = np.stack([-cp * sr, cr, sp * sr], axis=-1)
    e3 = np.stack([sp, np.zeros_like(sp), cp], axis=-1)
    forearm = np.cos(elbow_roll)[:, None] * e1 + np.sin(elbow_roll)[:, None] * (
        np.cos(elbow_yaw)[:, None] * e2 + np.sin(elbow_yaw)[:, None] * e3
    )
    return _arm_points(shoulder, e1, forearm, upper_arm_length, forearm_length)


def _excess(angles: np.ndarray) -> np.ndarray:
    """Sum over joints (T,) of how far angles (T, 4) lie outside Pepper's limits (rad)."""
    limits = pepper.RIGHT_ARM_LIMITS
    return np.sum(np.maximum(limits[:, 0] - angles, 0) + np.maximum(angles - limits[:, 1], 0), 1)


def _solve(u: np.ndarray, f: np.ndarray, branch: int) -> np.ndarray:
    """Angles (T, 4) putting the elbow offset's direction on ``u`` and the forearm on ``f``
    (unit (T, 3)); ``branch`` 0 or 1 picks one of the two shoulder solutions."""
    # y is untouched by the pitch: sin(r + a) * |xy| = u_y (a = _UPPER_ANGLE)
    s = np.arcsin(np.clip(u[:, 1] / _UPPER_XY, -1.0, 1.0))
    roll = s - _UPPER_ANGLE if branch == 0 else -np.pi - s - _UPPER_ANGLE
    v = np.einsum("tij,j->ti", _rot_z(roll), _UPPER)  # before the pitch
    # Ry(p) v = u in the xz-plane: the angle of (x, -z) advances by p
    pitch = np.arctan2(-u[:, 2], u[:, 0]) - np.arctan2(-v[:, 2], v[:, 0])
    pitch = (pitch + np.pi) % (2 * np.pi) - np.pi
    local = np.einsum("tji,tj->ti", _elbow_frame(pitch, roll), f)  # f in the elbow frame
    # Rx(ey) Rz(er) x = (cos er, sin er cos ey, sin er sin ey)
    elbow_roll = np.arccos(np.clip(local[:, 0], -1.0, 1.0))
    elbow_yaw = np.arctan2(local[:, 2], local[:, 1])
    return np.stack([pitch, roll, elbow_yaw, elbow_roll], axis=1)


def retarget_right_arm(positions: np.ndarray, clip: bool = True) -> np.ndarray:
    """Pepper right-arm angles (T, 4) from shoulder, elbow, wrist positions (T, 9).

    Angles are in ``pepper.RIGHT_ARM_JOINTS`` order, clipped with
    :func:`pepper.clip_to_limits` unless ``clip=False``. Of the two exact solutions per
    frame (shoulder roll r or -pi - r - 2 a with the pitch turned by pi), the one with
    the smaller excess beyond Pepper's limits is taken (the first on a tie).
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
    first, second = _solve(u, f, 0), _solve(u, f, 1)
    take_second = _excess(second) < _excess(first) - 1e-12
    angles = np.where(take_second[:, None], second, first)
    return pepper.clip_to_limits(angles) if clip else angles


def clipped_fractions(demos, side: str = "follower") -> pd.DataFrame:
    """Fraction of frames whose retargeted angle lies outside Pepper's limits (and is clipped),
    per interaction and joint, over demonstrations with an arm (shoulder, elbow, wrist xyz
    first) as their ``side`` (``"follower"`` or ``"leader"``).

    Tidy columns: ``interaction, joint, n_frames, clipped_fraction``; the joint ``any`` counts
    the frames with at least one clipped angle.
    """
    if side not in ("follower", "leader"):
        raise ValueError(f"side must be 'follower' or 'leader', found {side!r}")
    frames: dict[str, list[np.ndarray]] = {}
    for demo in demos:
        arm = getattr(demo, side)
        if arm is None or arm.shape[1] < 9:
            raise ValueError(
                f"demo {demo.source_id!r}: its {side} has no shoulder, elbow, wrist xyz "
                f"(9 columns); found {None if arm is None else arm.shape}"
            )
        raw = retarget_right_arm(arm[:, :9], clip=False)
        frames.setdefault(demo.interaction, []).append(pepper.outside_limits(raw))
    if not frames:
        raise ValueError("no demonstrations to count clipped frames of")
    rows = []
    for interaction, masks in frames.items():
        mask = np.vstack(masks)
        for j, joint in enumerate((*pepper.RIGHT_ARM_JOINTS, "any")):
            column = mask.any(axis=1) if joint == "any" else mask[:, j]
            rows.append(
                {
                    "interaction": interaction,
                    "joint": joint,
                    "n_frames": int(len(mask)),
                    "clipped_fraction": float(column.mean()),
                }
            )
    return pd.DataFrame(rows)
