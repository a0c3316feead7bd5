"""NuiSI human-human data: classify test trajectories and predict person 2 from person 1."""

import numpy as np
import pytest

from hsmm_study.interaction.classification import classify_prefixes
from hsmm_study.interaction.prediction import predict_follower
from tests.conftest import shared_path

NAMES = ["hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump"]
LEADER, FOLLOWER = list(range(9)), list(range(9, 18))  # person 1 arm xyz, person 2 arm xyz
STEP = 3  # about 10 Hz keeps the four fits near a second


@pytest.fixture(scope="module")
def nuisi():
    hsmm = pytest.importorskip("hsmm_study.models.hsmm")
    data = np.load(shared_path("nuisi", "traj_data.npz"), allow_pickle=True)
    train = [np.asarray(x, dtype=float)[::STEP] for x in data["train_data"]]
    test = [np.asarray(x, dtype=float)[::STEP] for x in data["test_data"]]
    train_labels = [NAMES[int(y)] for y in data["train_labels"]]
    test_labels = [NAMES[int(y)] for y in data["test_labels"]]
    models, train_by_name = {}, {}
    for name in NAMES:
        demos = [x for x, y in zip(train, train_labels, strict=True) if y == name]
        model = hsmm.GaussianHSMM(n_states=6, n_iter=20, random_state=0)
        models[name] = model.fit(np.vstack(demos), [len(x) for x in demos]).params_
        train_by_name[name] = demos
    return models, train_by_name, test, test_labels


@pytest.mark.shared_data
@pytest.mark.slow  # fast set under 60 s CPU cold (issue 19); runs in the full suite
def test_nuisi_classification_from_the_leader(nuisi):
    models, _, test, labels = nuisi
    correct = {"majority_vote": 0, "log_likelihood": 0}
    for leader, label in zip(test, labels, strict=True):
        table = classify_prefixes(models, leader[:, LEADER], [0.6, 1.0], leader_dims=LEADER)
        for row in table[table["fraction"] == 1.0].itertuples():
            correct[row.classifier] += row.label == label
    for method, n in correct.items():
        assert n >= 0.8 * len(test), f"{method}: {n} of {len(test)} correct"


@pytest.mark.shared_data
def test_nuisi_follower_prediction_beats_the_mean_pose(nuisi):
    models, train, test, labels = nuisi
    model_sq, baseline_sq = [], []
    for demo, label in zip(test, labels, strict=True):
        pred = predict_follower(models[label], demo[:, LEADER], LEADER, FOLLOWER)
        mean_pose = np.vstack(train[label])[:, FOLLOWER].mean(axis=0)
        model_sq.append((pred.mean - demo[:, FOLLOWER]) ** 2)
        baseline_sq.append((mean_pose - demo[:, FOLLOWER]) ** 2)
    model_rmse = np.sqrt(np.mean(np.vstack(model_sq)))
    baseline_rmse = np.sqrt(np.mean(np.vstack(baseline_sq)))
    assert model_rmse < 0.7 * baseline_rmse
