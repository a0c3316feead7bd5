"""A newcomer's recordings in other units give the same results (metres vs millimetres,
per-frame vs per-second velocities): the default regularisation (``model.reg_scale=data``)
is relative to each feature's variance, so a change of units is a rescaling EM follows.

Each check first asserts that the two inputs really differ, then that the results agree.
"""

import numpy as np
import pandas as pd
import pytest

from hsmm_study.config import ModelConfig
from hsmm_study.data import INTERACTIONS, generate_synthetic
from hsmm_study.data.features import FeatureSpec
from hsmm_study.data.observations import build_observations
from hsmm_study.data.tidy import to_tidy_frame
from hsmm_study.experiments import classifier_accuracy
from hsmm_study.experiments.loading import load_observations
from hsmm_study.experiments.metrics import pooled_mse, predict
from hsmm_study.interaction.classification import classify_prefixes
from hsmm_study.interaction.fitting import fit_model
from tests.experiments.conftest import compose_config

HAND = {f"leader_right_wrist_{a}": f"hand_{a}" for a in "xyz"}
#: Not a round number, so that a rate that is ignored cannot pass for 1.
RATE_HZ = 29.4
FRACTIONS = (0.2, 0.4, 0.6, 1.0)


def _velocity_dims(obs) -> np.ndarray:
    return np.array([i for i, c in enumerate(obs.columns) if c.endswith("_vel")])


def _fit_predict_classify(obs):
    """Per interaction a small HSMM; the follower predictions of every test demo, the
    classifier decisions on its prefixes and the pooled follower-position MSE."""
    model = ModelConfig(n_states=3, n_iter=5)
    models = {name: fit_model(model, "hsmm", seqs, 3, random_state=0,
                              feature_variance=obs.feature_variance)
              for name, seqs in obs.train.items()}
    predictions, decisions, pairs = [], [], []
    for name, sequences in obs.test.items():
        for sequence in sequences:
            prediction = predict(models[name], sequence, obs)
            predictions.append(prediction)
            pairs.append((prediction, sequence[:, obs.follower_dims]))
            labels = classify_prefixes(models, sequence[:, obs.leader_dims], FRACTIONS,
                                       leader_dims=obs.leader_dims)
            decisions.append(labels[["fraction", "classifier", "label"]])
    mse = pooled_mse(pairs, dims=obs.follower_position_dims)
    return predictions, pd.concat(decisions, ignore_index=True), mse


def test_per_second_velocities_change_the_inputs_not_the_results():
    dataset = generate_synthetic(5, INTERACTIONS[:3], rate_hz=RATE_HZ, random_state=3)
    per_frame = build_observations(dataset, FeatureSpec())
    per_second = build_observations(dataset, FeatureSpec(velocity_units="per_second"))
    velocity = _velocity_dims(per_frame)
    position = np.setdiff1d(np.arange(len(per_frame.columns)), velocity)
    assert velocity.size == 6 and per_second.columns == per_frame.columns
    # the inputs differ: velocity dims scaled by the rate, positions untouched
    for name in per_frame.train:
        for a, b in zip(per_frame.train[name], per_second.train[name], strict=True):
            assert not np.array_equal(a, b)
            np.testing.assert_array_equal(b[:, position], a[:, position])
            np.testing.assert_allclose(b[:, velocity], RATE_HZ * a[:, velocity], rtol=1e-12)
    np.testing.assert_allclose(per_second.feature_variance[velocity],
                               RATE_HZ**2 * per_frame.feature_variance[velocity], rtol=1e-10)

    pred_a, decisions_a, mse_a = _fit_predict_classify(per_frame)
    pred_b, decisions_b, mse_b = _fit_predict_classify(per_second)
    follower_velocity = np.array([i for i, c in enumerate(per_frame.follower_columns)
                                  if c.endswith("_vel")])
    follower_position = per_frame.follower_position_dims
    for a, b in zip(pred_a, pred_b, strict=True):
        # predictions in the corresponding units: positions equal, velocities x rate
        np.testing.assert_allclose(b[:, follower_position], a[:, follower_position],
                                   rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(b[:, follower_velocity], RATE_HZ * a[:, follower_velocity],
                                   rtol=1e-6, atol=1e-9 * RATE_HZ)
    assert len(decisions_a) == 2 * len(FRACTIONS) * sum(map(len, per_frame.test.values()))
    pd.testing.assert_frame_equal(decisions_b, decisions_a)
    assert mse_a > 0
    assert mse_b == pytest.approx(mse_a, rel=1e-8)


def test_per_second_velocities_follow_the_resampled_rate():
    """After resampling to n_steps, per second means per second of the recording: the
    per-frame change times the resampled sequence's rate (n_steps - 1) / duration."""
    dataset = generate_synthetic(2, interactions=["hand_wave"], rate_hz=RATE_HZ,
                                 random_state=1)
    demo = dataset.demos[0]
    spec = dict(follower_joints=(), n_steps=40)
    a = build_observations(dataset, FeatureSpec(**spec)).train["hand_wave"][0]
    b = build_observations(dataset, FeatureSpec(velocity_units="per_second", **spec)
                           ).train["hand_wave"][0]
    duration_s = (demo.n_frames - 1) / RATE_HZ
    np.testing.assert_allclose(b[:, 3:], a[:, 3:] * (40 - 1) / duration_s, rtol=1e-12)
    np.testing.assert_array_equal(b[:, :3], a[:, :3])


def test_velocity_units_must_be_a_known_word():
    with pytest.raises(ValueError, match="velocity_units must be one of.*found 'per_minute'"):
        FeatureSpec(velocity_units="per_minute")


def _recordings(tmp_path, name: str, scale: float) -> str:
    frame = to_tidy_frame(generate_synthetic(8, random_state=4))
    frame = frame[["demo_id", "interaction", "split", "frame", *HAND]].rename(columns=HAND)
    frame[list(HAND.values())] *= scale
    path = tmp_path / f"{name}.csv"
    frame.to_csv(path, index=False)
    return str(path)


def _config(path: str, *overrides):
    return compose_config(["experiment=classifier_accuracy", "dataset=tidy",
                           f"dataset.path={path}", "dataset.leader=[hand_x,hand_y,hand_z]",
                           "dataset.follower=[]", f"dataset.rate_hz={RATE_HZ}", "repeats=2",
                           "experiment.batch_size=4", "model.n_iter=8",
                           "experiment.fractions=[0.2,0.4,0.6]", *overrides])


def _inputs(cfg) -> np.ndarray:
    _, obs = load_observations(cfg)
    return np.concatenate([s for seqs in obs.train.values() for s in seqs])


def _accuracy(tmp_path, cfg) -> pd.Series:
    out = tmp_path / f"run-{len(list(tmp_path.iterdir()))}"
    out.mkdir()
    results = classifier_accuracy.run(cfg, out)
    correct = results[results["metric"] == "n_correct"]
    return correct.set_index(["repeat", "classifier", "fraction", "interaction"])["value"]


@pytest.mark.slow
def test_classifier_accuracy_is_the_same_in_any_units(tmp_path):
    metres = _recordings(tmp_path, "metres", 1.0)
    millimetres = _recordings(tmp_path, "millimetres", 1000.0)
    reference_cfg = _config(metres)
    variants = {
        "millimetres": _config(millimetres),
        "per_second": _config(metres, "features.velocity_units=per_second"),
    }
    reference_inputs = _inputs(reference_cfg)
    reference = _accuracy(tmp_path, reference_cfg)
    assert reference.sum() > 0
    for name, cfg in variants.items():
        inputs = _inputs(cfg)
        assert inputs.shape == reference_inputs.shape, name
        assert not np.allclose(inputs, reference_inputs), f"{name}: the inputs do not differ"
        pd.testing.assert_series_equal(_accuracy(tmp_path, cfg), reference, obj=name)
