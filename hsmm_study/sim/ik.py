"""Regularised inverse kinematics of Pepper's right hand (damped least squares).

Each iteration solves, for the step ``dq``,

    min  |e - J dq|^2 + w |q + dq - q_ref|^2 + lambda^2 |dq|^2

with ``e`` the position error of the palm centre (the hand point of the metrics), ``J``
its Jacobian, ``q_ref`` the reference posture (the HSMM prediction),
``w = posture_weight`` (m^2 per rad^2) and ``lambda = damping``; the result is clipped to
Pepper's joint limits. The posture term keeps the solution near ``q_ref`` along the arm's
redundant direction and when the target is out of reach; the damping keeps steps finite
near singular poses. Joints at a limit that a step would push outwards are frozen for that
step (an active set), so the others still move.
"""

from typing import NamedTuple

import numba
import numpy as np

from hsmm_study.data.pepper import RIGHT_ARM_LIMITS
from hsmm_study.sim.kinematics import (
    _PALM_REACH,
    _SHOULDER_WORLD,
    ELBOW_OFFSET,
    ELBOW_PITCH,
    _hand_and_jacobian,
)


@numba.njit(cache=True)
def _solve(
    target, q_ref, q, lower, upper, weight, damping_sq, n_iter, tol, max_step
):  # pragma: no cover
    iteration = 0
    for iteration in range(1, n_iter + 1):  # noqa: B007 - the count is returned
        hand, jac = _hand_and_jacobian(q, _SHOULDER_WORLD, ELBOW_OFFSET, _PALM_REACH, ELBOW_PITCH)
        normal = jac.T @ jac + (weight + damping_sq) * np.eye(4)
        rhs = jac.T @ (target - hand) - weight * (q - q_ref)
        free = np.ones(4, dtype=np.bool_)
        step = np.zeros(4)
        for _ in range(4):  # active set: freeze joints at a limit that the step pushes outwards
            a = normal.copy()
            b = rhs.copy()
            for i in range(4):
                if not free[i]:
                    a[i, :] = 0.0
                    a[:, i] = 0.0
                    a[i, i] = 1.0
                    b[i] = 0.0
            step = np.linalg.solve(a, b)
            changed = False
            for i in range(4):
                if free[i] and (
                    (q[i] <= lower[i] and step[i] < 0) or (q[i] >= upper[i] and step[i] > 0)
                ):
                    free[i] = False
                    changed = True
            if not changed:
                break
        largest = np.max(np.abs(step))
        if largest > max_step:
            step = step * (max_step / largest)
        q_new = np.minimum(np.maximum(q + step, lower), upper)
        moved = np.max(np.abs(q_new - q))
        q = q_new
        if moved < tol:
            break
    hand, _ = _hand_and_jacobian(q, _SHOULDER_WORLD, ELBOW_OFFSET, _PALM_REACH, ELBOW_PITCH)
    return q, np.sqrt(np.sum((target - hand) ** 2)), iteration


class IKResult(NamedTuple):
    angles: np.ndarray  # (4,)
    error: float  # final hand position error (m)
    n_iter: int


def solve_ik(
    target,
    q_ref,
    q_start=None,
    damping: float = 0.02,
    posture_weight: float = 1e-4,
    n_iter: int = 20,
    tol: float = 1e-5,
    max_step: float = 0.2,
) -> IKResult:
    """Right-arm angles whose hand reaches ``target`` (3,) while staying close to ``q_ref`` (4,).

    Starts from ``q_start`` (default ``q_ref``); steps are at most ``max_step`` rad per joint;
    stops when a step is shorter than ``tol`` rad or after ``n_iter`` steps.
    """
    target = np.asarray(target, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ValueError(f"target must be a finite (3,) position, found {target!r}")
    if q_ref.shape != (4,) or not np.isfinite(q_ref).all():
        raise ValueError(f"q_ref must be 4 finite right-arm angles, found {q_ref!r}")
    if damping < 0 or posture_weight < 0 or damping == posture_weight == 0:
        raise ValueError(
            f"damping and posture_weight must be >= 0 and not both 0, found "
            f"damping={damping}, posture_weight={posture_weight}"
        )
    if not max_step > 0:
        raise ValueError(f"max_step must be > 0, found {max_step}")
    if n_iter < 1:
        raise ValueError(f"n_iter must be >= 1, found {n_iter}")
    lower = np.ascontiguousarray(RIGHT_ARM_LIMITS[:, 0])
    upper = np.ascontiguousarray(RIGHT_ARM_LIMITS[:, 1])
    start = q_ref if q_start is None else np.asarray(q_start, dtype=float)
    if start.shape != (4,) or not np.isfinite(start).all():
        raise ValueError(f"q_start must be 4 finite right-arm angles, found {start!r}")
    q, error, iterations = _solve(
        target,
        q_ref.copy(),
        np.clip(start, lower, upper),
        lower,
        upper,
        float(posture_weight),
        float(damping) ** 2,
        int(n_iter),
        float(tol),
        float(max_step),
    )
    return IKResult(q, float(error), int(iterations))
