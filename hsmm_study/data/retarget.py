"""Pepper right-arm angles from shoulder, elbow and wrist positions, by bounded inverse kinematics.

Frame convention: the body frame of the arm being retargeted, x forward, y to its left,
z up (metres): the NuiSI body frame of a person, or Pepper's torso frame. The arm model is
Pepper's kinematic chain (:mod:`hsmm_study.data.pepper`; the same numbers as ``pepper.urdf``
and :mod:`hsmm_study.sim.kinematics`):

- the elbow (the elbow-yaw joint) lies at ``Ry(p) Rz(r) ELBOW_OFFSET`` from the shoulder
  (shoulder pitch ``p``, shoulder roll ``r``; the URDF's 15 mm elbow offset included);
- the wrist lies ``|WRIST_OFFSET|`` along ``f = Ry(p) Rz(r) Ry(ELBOW_PITCH) Rx(ey) Rz(er) x``
  from the elbow (elbow yaw ``ey``, elbow roll ``er``; the fixed -9 degree elbow pitch
  included), the palm centre ``PALM_OFFSET`` further along ``f``.

The human arm is first scaled to Pepper's segments (:func:`scaled_arm`): the upper arm's
direction times ``|ELBOW_OFFSET|``, then the forearm's direction times ``|WRIST_OFFSET|``
(and ``PALM_OFFSET`` more for the palm). :func:`retarget_right_arm` then solves, per frame,
the bounded least-squares problem (bounds: Pepper's joint limits)

    min_q |palm(q) - palm*|^2 + elbow_weight^2 |elbow_dir(q) - elbow_dir*|^2
          (+ smoothing_weight^2 |q - q_previous|^2 after the first frame)

with the palm centre as the primary target (metres, weight 1) and the upper arm's direction
as the secondary one (unit vectors, ``elbow_weight`` = :data:`ELBOW_WEIGHT` metres), by a
projected Levenberg-Marquardt (compiled, :func:`_solve_frame`). Each frame starts from the
previous frame's angles, so the solution stays on one branch through time; the first frame
(and every frame with ``independent_frames=True``) starts from a few seeds, the best kept:
the two exact solutions of the directions (:func:`_exact_solutions`, clipped), the rest pose
and the middle of the limits. Later frames are also pulled towards the previous frame's
angles (``smoothing_weight`` = :data:`SMOOTHING_WEIGHT` m/rad), which decides the angles
where the targets do not; a later frame whose palm misses its target by more than
:data:`SWITCH_MARGIN` is solved again without the pull, from the previous frame's angles and
from the seeds, and one of those replaces the pulled solution only when it reaches the palm
(within :data:`REACH_TOLERANCE`). The pull assumes a trajectory: for unrelated poses pass
``independent_frames=True``. Where the human arm lies inside Pepper's limits, the solution
is the exact one (the angles of the directions, up to a lag of the palm by a fraction of a
millimetre that the pull makes); where it does not, the joints at a limit are the clipped
ones and the palm is still reached when the other joints can make up for them
(:func:`retarget_right_arm_detailed` reports both).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import pandas as pd

from hsmm_study.data import pepper

_EPS = 1e-12
_UPPER = pepper.ELBOW_OFFSET / np.linalg.norm(pepper.ELBOW_OFFSET)
# the roll that the elbow offset's own direction adds: Rz(r) applied to _UPPER has its
# xy-part at angle r + _UPPER_ANGLE
_UPPER_XY = float(np.hypot(_UPPER[0], _UPPER[1]))
_UPPER_ANGLE = float(np.arctan2(_UPPER[1], _UPPER[0]))

#: Pepper's segment lengths (m): shoulder to elbow-yaw joint, elbow to wrist-yaw joint, and
#: elbow to palm centre.
PEPPER_UPPER_ARM = float(np.linalg.norm(pepper.ELBOW_OFFSET))
PEPPER_FOREARM = float(np.linalg.norm(pepper.WRIST_OFFSET))
PEPPER_PALM_REACH = PEPPER_FOREARM + pepper.PALM_OFFSET
#: Weight (m) of the upper arm's direction against the palm position (m): a unit of
#: direction difference (about 57 degrees) costs as much as 20 mm of palm error.
ELBOW_WEIGHT = 0.02
#: Weight (m/rad) of the change from the previous frame's angles: one radian of change
#: costs as much as 15 mm of palm error. It keeps the arm still where the targets do not
#: decide the angles (a straight elbow; shoulder roll near -85 degrees, where pitch and
#: elbow yaw turn about nearly one axis) and lags the palm by a fraction of a millimetre.
SMOOTHING_WEIGHT = 0.015
#: A frame's palm is "reached" when it lands within this distance (m) of its target.
REACH_TOLERANCE = 1e-3
#: A warm start whose palm misses by more than this (m) is tried against the seeds.
SWITCH_MARGIN = 0.01
#: Frame-to-frame angle change (rad) counted as a jump by :func:`clipped_fractions`.
JUMP_THRESHOLD = np.deg2rad(30.0)
_MAX_ITER = 100
#: Pepper's chain for the compiled solver: ELBOW_OFFSET (3), ELBOW_PITCH, PEPPER_PALM_REACH.
_CHAIN = np.array([*pepper.ELBOW_OFFSET, pepper.ELBOW_PITCH, PEPPER_PALM_REACH])
_UNBOUNDED = np.array([[-1e3, 1e3]] * 4)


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


def _exact_solutions(u: np.ndarray, f: np.ndarray, branch: int) -> np.ndarray:
    """Angles (T, 4) putting the elbow offset's direction on ``u`` and the forearm on ``f``
    (unit (T, 3)) without regard to the limits; ``branch`` 0 or 1 picks one of the two
    shoulder solutions (roll r, or its mirror -pi - r - 2 a with the pitch turned by pi)."""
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


def _excess(angles: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Sum over joints (T,) of how far angles (T, 4) lie outside ``limits`` (rad)."""
    return np.sum(np.maximum(limits[:, 0] - angles, 0) + np.maximum(angles - limits[:, 1], 0), 1)


#: The axes (0=x, 1=y, 2=z) of the chain's rotations: Ry(q0), Rz(q1), Ry(elbow pitch),
#: Rx(q2), Rz(q3).
_CHAIN_AXES = np.array([1, 2, 1, 0, 2])

# The kernels below are few and written as scalar loops on arrays allocated once per call:
# each compiled function, array expression or allocation signature costs compile time of its
# own (docs/DEVELOPING.md), and the arithmetic, in the same order, gives the same bits.


@numba.njit(cache=True)
def _residual(q, chain, palm_target, elbow_target, elbow_weight, reference, smooth, r,
              jac):  # pragma: no cover - compiled
    """Fill ``r`` (6,) with the palm error (m) and the weighted upper-arm direction error, and
    ``jac`` (6, 4) with their Jacobian, for angles ``q`` (4,) in the shoulder frame
    (``chain`` is :data:`_CHAIN`); the cost |r|^2 + smooth |q - reference|^2."""
    ep = chain[3]
    reach = chain[4]
    # rows 3n..3n+2: the frame after the chain's rotation n (:data:`_CHAIN_AXES`), r1 = Ry(q0),
    # r2 = r1 Rz(q1), r2e, r3, r4, the products by loops
    frames = np.empty((15, 3))
    rot = np.empty((3, 3))
    for n in range(5):
        angle = (q[0], q[1], ep, q[2], q[3])[n]
        c, s = np.cos(angle), np.sin(angle)
        axis = _CHAIN_AXES[n]
        i, j = (axis + 1) % 3, (axis + 2) % 3  # rot[i, j] = -sin
        for row in range(3):
            for col in range(3):
                rot[row, col] = 0.0
        rot[axis, axis] = 1.0
        rot[i, i] = c
        rot[j, j] = c
        rot[i, j] = -s
        rot[j, i] = s
        for row in range(3):
            for col in range(3):
                if n == 0:
                    frames[row, col] = rot[row, col]
                else:
                    total = 0.0
                    for k in range(3):
                        total += frames[3 * n - 3 + row, k] * rot[k, col]
                    frames[3 * n + row, col] = total
    norm = np.sqrt(chain[0] * chain[0] + chain[1] * chain[1] + chain[2] * chain[2])
    # rows: the elbow, the palm, the upper arm's direction, the lever of the forearm's joints,
    # then the four joint axes
    points = np.empty((8, 3))
    for k in range(3):
        points[0, k] = (frames[3 + k, 0] * chain[0] + frames[3 + k, 1] * chain[1]
                        + frames[3 + k, 2] * chain[2])
        points[1, k] = points[0, k] + reach * frames[12 + k, 0]
        points[2, k] = points[0, k] / norm
        points[3, k] = points[1, k] - points[0, k]
        points[4, k] = 0.0
        points[5, k] = frames[k, 2]  # r1's column 2
        points[6, k] = frames[6 + k, 0]  # r2e's column 0
        points[7, k] = frames[9 + k, 2]  # r3's column 2
    points[4, 1] = 1.0  # the shoulder pitch's axis, y
    for i in range(4):
        a0, a1, a2 = points[4 + i, 0], points[4 + i, 1], points[4 + i, 2]
        lever = 1 + 2 * (i // 2)  # the palm for the shoulder's joints, else palm - elbow
        jac[0, i] = a1 * points[lever, 2] - a2 * points[lever, 1]
        jac[1, i] = a2 * points[lever, 0] - a0 * points[lever, 2]
        jac[2, i] = a0 * points[lever, 1] - a1 * points[lever, 0]
        if i < 2:
            jac[3, i] = elbow_weight * (a1 * points[2, 2] - a2 * points[2, 1])
            jac[4, i] = elbow_weight * (a2 * points[2, 0] - a0 * points[2, 2])
            jac[5, i] = elbow_weight * (a0 * points[2, 1] - a1 * points[2, 0])
        else:
            jac[3, i] = 0.0
            jac[4, i] = 0.0
            jac[5, i] = 0.0
    for k in range(3):
        r[k] = points[1, k] - palm_target[k]
        r[3 + k] = elbow_weight * (points[2, k] - elbow_target[k])
    cost = 0.0
    for k in range(6):
        cost += r[k] * r[k]
    for i in range(4):
        change = q[i] - reference[i]
        cost += smooth * (change * change)
    return cost


@numba.njit(cache=True)
def _solve_frame(q0, reference, smoothing_weight, lower, upper, chain, palm_target,
                 elbow_target, elbow_weight, max_iter, q):  # pragma: no cover - compiled
    """Projected Levenberg-Marquardt from ``q0`` on the palm and upper-arm residuals plus
    ``smoothing_weight^2 |q - reference|^2``: the angles in ``q`` (4,), and the cost and
    the palm error (m)."""
    smooth = smoothing_weight * smoothing_weight
    for i in range(4):
        q[i] = min(max(q0[i], lower[i]), upper[i])
    r, r_new = np.empty(6), np.empty(6)
    jac, jac_new = np.empty((6, 4)), np.empty((6, 4))
    gradient, step, q_new = np.empty(4), np.empty(4), np.empty(4)
    system, low = np.empty((4, 4)), np.empty((4, 4))
    cost = _residual(q, chain, palm_target, elbow_target, elbow_weight, reference, smooth, r, jac)
    damping = 1e-6
    for _ in range(max_iter):
        if cost < 1e-26:
            break
        for i in range(4):
            total = 0.0
            for k in range(6):
                total += jac[k, i] * r[k]
            gradient[i] = total + smooth * (q[i] - reference[i])
            step[i] = -gradient[i]  # the right-hand side, then the step
            for j in range(4):
                total = 0.0
                for k in range(6):
                    total += jac[k, i] * jac[k, j]
                system[i, j] = total
        for i in range(4):
            pinned = ((q[i] <= lower[i] and gradient[i] > 0.0)
                      or (q[i] >= upper[i] and gradient[i] < 0.0))
            if pinned:  # the descent direction leaves the box: hold the joint at its limit
                for j in range(4):
                    system[i, j] = 0.0
                    system[j, i] = 0.0
                system[i, i] = 1.0
                step[i] = 0.0
            else:
                system[i, i] += damping + smooth
        # the step: system (symmetric positive definite) by its Cholesky factor ``low``
        for i in range(4):
            for j in range(i + 1):
                total = system[i, j]
                for k in range(j):
                    total -= low[i, k] * low[j, k]
                if i == j:
                    low[i, i] = np.sqrt(max(total, 1e-300))
                else:
                    low[i, j] = total / low[j, j]
        for i in range(4):
            for k in range(i):
                step[i] -= low[i, k] * step[k]
            step[i] /= low[i, i]
        for back in range(4):
            i = 3 - back
            for k in range(i + 1, 4):
                step[i] -= low[k, i] * step[k]
            step[i] /= low[i, i]
        largest = abs(step[0])
        for i in range(1, 4):
            largest = max(largest, abs(step[i]))
        if largest > 0.5:  # at most 0.5 rad per iteration
            scale = 0.5 / largest
            for i in range(4):
                step[i] *= scale
        for i in range(4):
            q_new[i] = min(max(q[i] + step[i], lower[i]), upper[i])
        moved = abs(q_new[0] - q[0])
        for i in range(1, 4):
            moved = max(moved, abs(q_new[i] - q[i]))
        if moved < 1e-13:
            if damping > 1e4:
                break
            damping *= 10.0
            continue
        cost_new = _residual(q_new, chain, palm_target, elbow_target, elbow_weight, reference,
                             smooth, r_new, jac_new)
        if cost_new < cost:
            for i in range(4):
                q[i] = q_new[i]
            for k in range(6):
                r[k] = r_new[k]
                for i in range(4):
                    jac[k, i] = jac_new[k, i]
            improved = cost - cost_new
            cost = cost_new
            damping = max(damping * 0.1, 1e-15)
            if moved < 1e-11 or improved < 1e-14 * cost:
                break
        else:
            damping *= 10.0
            if damping > 1e4:
                break
    return cost, np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])


@numba.njit(cache=True)
def _track(palm_targets, elbow_targets, seeds, lower, upper, chain, elbow_weight, smoothing_weight,
           independent, reach_tolerance, switch_margin, max_iter):  # pragma: no cover
    """Angles (T, 4) and palm errors (T,) of a trajectory, each frame warm-started from the
    last and pulled towards it by ``smoothing_weight`` (from the seeds (T, S, 4), without
    the pull, on the first frame and on every frame when ``independent``)."""
    n = palm_targets.shape[0]
    angles = np.empty((n, 4))
    errors = np.empty(n)
    previous, best, q = np.empty(4), np.empty(4), np.empty(4)
    for i in range(4):
        previous[i] = 0.0
    for t in range(n):
        warm = t > 0 and not independent
        for i in range(4):
            best[i] = previous[i]
        best_cost, best_error = np.inf, np.inf
        if warm:
            best_cost, best_error = _solve_frame(
                previous, previous, smoothing_weight, lower, upper, chain, palm_targets[t],
                elbow_targets[t], elbow_weight, max_iter, best)
        if not warm or best_error > switch_margin:
            # without the pull: from the previous frame's angles (warm), then from the seeds
            for s in range(-1 if warm else 0, seeds.shape[1]):
                if best_cost < 1e-20:  # exact: no seed can do better
                    break
                start = previous if s < 0 else seeds[t, s]
                cost, error = _solve_frame(
                    start, previous, 0.0, lower, upper, chain, palm_targets[t],
                    elbow_targets[t], elbow_weight, max_iter, q)
                if warm:  # replaces the pulled warm start only when it reaches the palm
                    # that the pulled warm start misses by more than the margin
                    better = error <= reach_tolerance
                    warm = not better  # once one has, the rest compete by cost
                else:
                    better = cost < best_cost
                if better:
                    best_cost, best_error = cost, error
                    for i in range(4):
                        best[i] = q[i]
        for i in range(4):
            angles[t, i] = best[i]
            previous[i] = best[i]
        errors[t] = best_error
    return angles, errors


class RetargetResult(NamedTuple):
    """What :func:`retarget_right_arm_detailed` found, per frame."""

    angles: np.ndarray  # (T, 4) in pepper.RIGHT_ARM_JOINTS order (rad)
    hand_error: np.ndarray  # (T,) palm centre to the scaled human palm (m)
    at_limit: np.ndarray  # (T, 4) bool: the joint sits at one of its limits (clipped)
    reached: np.ndarray  # (T,) bool: hand_error <= REACH_TOLERANCE


def _checked_positions(positions) -> tuple[np.ndarray, np.ndarray]:
    """Unit upper-arm and forearm directions (T, 3) each, after checking ``positions``."""
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    if positions.ndim != 2 or positions.shape[1] != 9:
        raise ValueError(
            f"expected shoulder, elbow, wrist positions of shape (T, 9), found {positions.shape}"
        )
    if not np.isfinite(positions).all():
        row = int(np.flatnonzero(~np.isfinite(positions).all(axis=1))[0])
        raise ValueError(f"arm positions must be finite, found {positions[row].tolist()} "
                         f"at frame {row}")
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
    return upper / upper_len[:, None], fore / fore_len[:, None]


def scaled_arm(positions: np.ndarray) -> np.ndarray:
    """The arm (T, 12) scaled to Pepper's segments, shoulder at the origin: shoulder, elbow,
    wrist and palm centre xyz (the targets of :func:`retarget_right_arm`).

    The elbow lies ``|ELBOW_OFFSET|`` along the human upper arm, the wrist ``|WRIST_OFFSET|``
    and the palm centre ``|WRIST_OFFSET| + PALM_OFFSET`` along the human forearm from it.
    """
    u, f = _checked_positions(positions)
    elbow = PEPPER_UPPER_ARM * u
    return np.hstack([np.zeros_like(u), elbow, elbow + PEPPER_FOREARM * f,
                      elbow + PEPPER_PALM_REACH * f])


def pepper_arm(angles: np.ndarray) -> np.ndarray:
    """Pepper's shoulder, elbow, wrist and palm centre (T, 12), shoulder at the origin, for
    angles (T, 4): :func:`scaled_arm`'s points of the robot itself."""
    points = arm_positions(angles, PEPPER_UPPER_ARM, PEPPER_FOREARM)
    forearm = (points[:, 6:9] - points[:, 3:6]) / PEPPER_FOREARM
    return np.hstack([points, points[:, 6:9] + pepper.PALM_OFFSET * forearm])


def retarget_right_arm_detailed(
    positions: np.ndarray,
    clip: bool = True,
    independent_frames: bool = False,
    elbow_weight: float = ELBOW_WEIGHT,
    smoothing_weight: float = SMOOTHING_WEIGHT,
) -> RetargetResult:
    """Pepper right-arm angles for shoulder, elbow, wrist positions (T, 9), with the palm
    error and the clipped joints of every frame.

    Bounded least squares on the scaled arm's palm centre and upper-arm direction (module
    docstring). ``clip=False`` drops Pepper's limits (then every frame is reached exactly:
    the angles of the two directions, on the branch continued from the first frame).
    ``independent_frames=True`` solves each frame on its own from the seeds (for poses that
    are not a trajectory).
    """
    if not np.isfinite(elbow_weight) or elbow_weight <= 0:
        raise ValueError(f"elbow_weight must be a positive number of metres, found "
                         f"{elbow_weight!r}")
    if not np.isfinite(smoothing_weight) or smoothing_weight < 0:
        raise ValueError(f"smoothing_weight must be a number of metres per radian >= 0, "
                         f"found {smoothing_weight!r}")
    u, f = _checked_positions(positions)
    targets = scaled_arm(positions)
    limits = pepper.RIGHT_ARM_LIMITS if clip else _UNBOUNDED
    lower = np.ascontiguousarray(limits[:, 0], dtype=float)
    upper = np.ascontiguousarray(limits[:, 1], dtype=float)
    n = len(u)
    first, second = _exact_solutions(u, f, 0), _exact_solutions(u, f, 1)
    swap = (_excess(second, limits) < _excess(first, limits))[:, None]
    seeds = np.stack(
        [np.where(swap, second, first), np.where(swap, first, second),
         np.broadcast_to(pepper.REST_POSE, (n, 4)),
         np.broadcast_to(pepper.RIGHT_ARM_LIMITS.mean(axis=1), (n, 4))], axis=1)
    angles, errors = _track(
        np.ascontiguousarray(targets[:, 9:12]), np.ascontiguousarray(u),
        np.ascontiguousarray(seeds), lower, upper, _CHAIN, float(elbow_weight),
        float(smoothing_weight), bool(independent_frames), REACH_TOLERANCE, SWITCH_MARGIN,
        _MAX_ITER)
    at_limit = (angles <= lower) | (angles >= upper) if clip else np.zeros((n, 4), bool)
    return RetargetResult(angles, errors, at_limit, errors <= REACH_TOLERANCE)


def retarget_right_arm(
    positions: np.ndarray, clip: bool = True, independent_frames: bool = False
) -> np.ndarray:
    """Pepper right-arm angles (T, 4) in ``pepper.RIGHT_ARM_JOINTS`` order from shoulder,
    elbow, wrist positions (T, 9): :func:`retarget_right_arm_detailed`'s angles."""
    return retarget_right_arm_detailed(positions, clip, independent_frames).angles


def angle_jumps(angles: np.ndarray, threshold: float = JUMP_THRESHOLD) -> np.ndarray:
    """Boolean (T - 1, 4): which joints change by more than ``threshold`` (rad) between
    consecutive frames of angles (T, 4)."""
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    if angles.ndim != 2 or angles.shape[1] != 4:
        raise ValueError(f"expected angles of shape (T, 4), found {angles.shape}")
    return np.abs(np.diff(angles, axis=0)) > threshold


def clipped_fractions(demos, side: str = "follower") -> pd.DataFrame:
    """How the retargeting of each interaction's demonstrations went, per joint: the fraction
    of frames in which the joint is clipped (held at one of Pepper's limits by
    :func:`retarget_right_arm_detailed`) and its frame-to-frame jumps over 30 degrees, with
    the palm errors of the interaction, over demonstrations with an arm (shoulder, elbow,
    wrist xyz first) as their ``side`` (``"follower"`` or ``"leader"``).

    Tidy columns: ``interaction, joint, n_frames, clipped_fraction, n_jumps``, then the
    interaction's ``unreached_fraction`` (palm more than :data:`REACH_TOLERANCE` from its
    target) and ``hand_error_median_mm``, ``hand_error_p95_mm``, ``hand_error_max_mm`` (the
    same on each of its rows); the joint ``any`` counts the frames with at least one
    clipped joint or jumping joint.
    """
    if side not in ("follower", "leader"):
        raise ValueError(f"side must be 'follower' or 'leader', found {side!r}")
    found: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for demo in demos:
        arm = getattr(demo, side)
        if arm is None or arm.shape[1] < 9:
            raise ValueError(
                f"demo {demo.source_id!r}: its {side} has no shoulder, elbow, wrist xyz "
                f"(9 columns); found {None if arm is None else arm.shape}"
            )
        result = retarget_right_arm_detailed(arm[:, :9])
        found.setdefault(demo.interaction, []).append(
            (result.at_limit, angle_jumps(result.angles), result.hand_error))
    if not found:
        raise ValueError("no demonstrations to count clipped frames of")
    rows = []
    for interaction, parts in found.items():
        clipped = np.vstack([part[0] for part in parts])
        jumps = np.vstack([part[1] for part in parts])
        error_mm = 1e3 * np.concatenate([part[2] for part in parts])
        shared = {
            "unreached_fraction": float(np.mean(error_mm > 1e3 * REACH_TOLERANCE)),
            "hand_error_median_mm": float(np.median(error_mm)),
            "hand_error_p95_mm": float(np.percentile(error_mm, 95)),
            "hand_error_max_mm": float(error_mm.max()),
        }
        for j, joint in enumerate((*pepper.RIGHT_ARM_JOINTS, "any")):
            column = clipped.any(axis=1) if joint == "any" else clipped[:, j]
            jumped = jumps.any(axis=1) if joint == "any" else jumps[:, j]
            rows.append(
                {
                    "interaction": interaction,
                    "joint": joint,
                    "n_frames": int(len(clipped)),
                    "clipped_fraction": float(column.mean()),
                    "n_jumps": int(jumped.sum()),
                    **shared,
                }
            )
    return pd.DataFrame(rows)
