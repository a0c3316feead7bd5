"""The paper (the thesis reproduced here): its own numbers and findings, as the report
quotes them beside ours.

Only what the paper states is here; a section with no number from the paper says so.
"""

from __future__ import annotations

import re

from hsmm_study.config import PAPER_STATES


def exponent(value: float) -> str:
    """``value`` in the paper's notation: ``1e-2``, ``1e-6``."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{value:.0e}")

#: The paper's main dataset and protocol.
DATASET = ("the Bütepage et al. human-human recordings (hand wave, handshake, rocket fist "
           "bump, parachute fist bump), 149 training / 39 test demonstrations")
#: Repeats on random training batches of 15 demonstrations.
REPEATS = 100
BATCH_SIZE = 15
#: The fewest and most training demonstrations of an interaction in the paper's data.
TRAIN_DEMOS_PER_INTERACTION = (24, 56)

#: States per interaction and the covariance regularisation of the paper's experiments.
STATES = dict(PAPER_STATES)
REG = 1e-2
#: The paper's choices as the report writes them: "4 / 4 / 8 / 3" and "1e-2".
STATES_TEXT = " / ".join(str(n) for n in STATES.values())
REG_TEXT = exponent(REG)

#: Overall classifier accuracy (%) by observed fraction of the leader's motion (Bütepage
#: human-human data, every demonstration resampled to 250 steps; majority-vote classifier).
CLASSIFIER_ACCURACY = {0.1: 49.3, 0.2: 71.1, 0.3: 87.8, 0.4: 97.4, 0.5: 98.7, 0.6: 98.5}
CLASSIFIER_METHOD = "majority_vote"

NOISE_FINDING = ("with the leader replaced by pure Gaussian noise the HSMM predicted the "
                 "follower clearly and significantly better than the HMM, while both "
                 "performed about the same on real leader data")
MODEL_COMPARISON_FINDING = ("HSMM and HMM performed about the same on real leader data; the "
                            "figures show mean, SD and min-max per approach with asterisks "
                            "for p < 0.05 against the main HSMM approach (two-sample t-test)")
REGULARISATION_VALUES = (1e-2, 1e-3, 1e-6)
INSPECTION_FINDING = ("the paper shows a trained model of a repetitive interaction "
                      "(handshake) and of a straight one (rocket fist bump): follower "
                      "trajectories with numbered Gaussians and the transition matrix")
SIMULATION_FINDING = ("the paper ran Pepper in simulation with the HSMM controller and a "
                      "hard-coded baseline; adapting the HSMM posture with inverse kinematics "
                      "to reach the human's hand is named there as the main open problem and "
                      "is this package's extension")

#: User study: within-subject, 15 recruited, 14 analysed, 2 algorithms x 2 trials each.
STUDY_PARTICIPANTS = 14
STUDY_RECRUITED = 15
#: Would-repeat answers: 16 of 28 yes for the HSMM algorithm, slightly fewer than for the
#: hard-coded one (whose count the paper gives only as "slightly more").
STUDY_WOULD_REPEAT = {"hsmm": "16 of 28 yes", "hard_coded": "slightly more than 16 of 28 yes"}
STUDY_AGE_MEAN, STUDY_AGE_SD = 24.29, 2.76
STUDY_GENDER = {"female": 3, "male": 11}
