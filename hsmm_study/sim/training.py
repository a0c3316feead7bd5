"""Models for the simulated trials: human wrist features joined with Pepper's angles.

Observation per frame (10 dims): the leader's wrist position and per-frame difference
(:func:`~hsmm_study.sim.controllers.leader_features`, dims 0-5), then the follower's arm
retargeted to Pepper's four right-arm angles (:func:`~hsmm_study.data.retarget.retarget_right_arm`,
dims 6-9).
"""

from __future__ import annotations

import logging

import numpy as np

from hsmm_study.data.core import Demonstration
from hsmm_study.data.retarget import retarget_right_arm
from hsmm_study.sim.controllers import leader_features

logger = logging.getLogger(__name__)

LEADER_DIMS = tuple(range(6))
FOLLOWER_DIMS = tuple(range(6, 10))


def trial_observations(demos) -> tuple[np.ndarray, np.ndarray]:
    """Stacked observations (sum T, 10) and ``lengths`` of demonstrations with a follower arm."""
    rows, lengths = [], []
    for demo in demos:
        if not isinstance(demo, Demonstration):
            raise TypeError(f"expected Demonstration, found {type(demo).__name__}")
        if demo.follower is None or demo.follower.shape[1] < 9 or demo.leader.shape[1] < 9:
            raise ValueError(
                f"demo {demo.source_id!r}: needs leader and follower shoulder, elbow, wrist xyz "
                f"(9 columns each); found leader {demo.leader.shape}, follower "
                f"{None if demo.follower is None else demo.follower.shape}"
            )
        angles = retarget_right_arm(demo.follower[:, :9])
        rows.append(np.hstack([leader_features(demo.leader), angles]))
        lengths.append(demo.n_frames)
    if not rows:
        raise ValueError("no demonstrations to build trial observations from")
    return np.vstack(rows), np.array(lengths)


def fit_trial_model(
    demos,
    n_states: int = 8,
    max_duration: int = 60,
    n_iter: int = 20,
    reg: float = 1e-3,
    random_state=None,
):
    """Fitted :class:`~hsmm_study.models.params.HSMMParams` of the trial observations."""
    from hsmm_study.models.hsmm import GaussianHSMM

    X, lengths = trial_observations(demos)
    model = GaussianHSMM(
        n_states=n_states,
        max_duration=max_duration,
        n_iter=n_iter,
        reg=reg,
        random_state=random_state,
    )
    model.fit(X, lengths)
    logger.info("fitted a %d-state HSMM on %d demos (%d frames)", n_states, len(lengths), len(X))
    return model.params_
