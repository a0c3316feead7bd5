"""Trials on the real NuiSI test demonstrations (skipped without ../shared/data)."""

import logging

import numpy as np
import pytest

from hsmm_study.data.nuisi import read_nuisi_npz
from hsmm_study.sim.controllers import HSMMController, HSMMIKController, contact_states
from hsmm_study.sim.metrics import trial_metrics
from hsmm_study.sim.scene import PepperScene
from hsmm_study.sim.trial import HumanModel, TrialSettings, run_trial
from tests.conftest import shared_path
from tests.sim.conftest import fit_trial_model

logger = logging.getLogger(__name__)
# the open-loop human, so that the distances measure the robot alone
SETTINGS = TrialSettings(control_rate_hz=100.0, physics_rate_hz=240.0,
                         human=HumanModel(kind="replay"))


@pytest.fixture(scope="module")
def nuisi():
    return read_nuisi_npz(shared_path("nuisi", "traj_data.npz"))


@pytest.mark.slow
@pytest.mark.shared_data
@pytest.mark.parametrize("interaction", ["handshake", "rocket_fist_bump"])
def test_ik_brings_the_hands_closer_in_contact_than_plain_hsmm(nuisi, interaction):
    train = [d for d in nuisi if d.split == "train" and d.interaction == interaction]
    test = [d for d in nuisi if d.split == "test" and d.interaction == interaction]
    assert len(test) == 3
    params = fit_trial_model(train, n_states=6, max_duration=80, n_iter=20, random_state=0)
    contact = contact_states(params, SETTINGS.placement)
    plain_distance, ik_distance, frame_ms = [], [], []
    with PepperScene(physics_rate_hz=SETTINGS.physics_rate_hz) as scene:
        for demo in test:
            plain = trial_metrics(run_trial(demo, HSMMController(params), SETTINGS, scene=scene))
            ik = trial_metrics(
                run_trial(
                    demo, HSMMIKController(HSMMController(params), contact), SETTINGS, scene=scene
                )
            )
            plain_distance.append(plain["distance_mean"])
            ik_distance.append(ik["distance_mean"])
            frame_ms.append(plain["compute_frame_median_ms"])
    logger.info(
        "%s mean contact distance: hsmm %s, hsmm_ik %s (m); hsmm filter step %s ms",
        interaction,
        np.round(plain_distance, 3),
        np.round(ik_distance, 3),
        np.round(frame_ms, 3),
    )
    assert np.all(np.array(ik_distance) < np.array(plain_distance))
    # a 100 Hz loop has 10 ms per step: the HSMM's filter step must use well under a tenth
    assert np.median(frame_ms) < 1.0
