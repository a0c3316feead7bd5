"""A newcomer's recordings in other units give the same results (metres vs millimetres,
per-frame vs per-second velocities): the default regularisation is relative to the data."""

import pandas as pd
import pytest

from hsmm_study.data import generate_synthetic
from hsmm_study.data.tidy import to_tidy_frame
from hsmm_study.experiments import classifier_accuracy
from tests.experiments.conftest import compose_config

HAND = {f"leader_right_wrist_{a}": f"hand_{a}" for a in "xyz"}


def _recordings(tmp_path, name: str, scale: float) -> str:
    frame = to_tidy_frame(generate_synthetic(8, random_state=4))
    frame = frame[["demo_id", "interaction", "split", "frame", *HAND]].rename(columns=HAND)
    frame[list(HAND.values())] *= scale
    path = tmp_path / f"{name}.csv"
    frame.to_csv(path, index=False)
    return str(path)


def _accuracy(tmp_path, path: str, rate_hz: float, *overrides) -> pd.Series:
    cfg = compose_config(["experiment=classifier_accuracy", "dataset=tidy",
                          f"dataset.path={path}", "dataset.leader=[hand_x,hand_y,hand_z]",
                          "dataset.follower=[]", f"dataset.rate_hz={rate_hz}", "repeats=2",
                          "experiment.batch_size=4", "model.n_iter=8",
                          "experiment.fractions=[0.2,0.4,0.6]", *overrides])
    out = tmp_path / f"run-{len(list(tmp_path.iterdir()))}"
    out.mkdir()
    results = classifier_accuracy.run(cfg, out)
    correct = results[results["metric"] == "n_correct"]
    return correct.set_index(["repeat", "classifier", "fraction", "interaction"])["value"]


@pytest.mark.slow
def test_classifier_accuracy_is_the_same_in_any_units(tmp_path):
    metres = _recordings(tmp_path, "metres", 1.0)
    millimetres = _recordings(tmp_path, "millimetres", 1000.0)
    reference = _accuracy(tmp_path, metres, 30.0)
    assert reference.sum() > 0
    pd.testing.assert_series_equal(_accuracy(tmp_path, millimetres, 30.0), reference)
    # velocities per frame instead of per second: the rate only scales the velocity dims
    pd.testing.assert_series_equal(_accuracy(tmp_path, metres, 1.0), reference)


@pytest.mark.slow
def test_absolute_reg_is_not_unit_free(tmp_path):
    """The same check fails with the reference's absolute reg: why it is not the default."""
    metres = _recordings(tmp_path, "metres", 1.0)
    millimetres = _recordings(tmp_path, "millimetres", 1000.0)
    absolute = ("model.reg_scale=absolute",)
    a = _accuracy(tmp_path, metres, 30.0, *absolute)
    b = _accuracy(tmp_path, millimetres, 30.0, *absolute)
    assert not a.equals(b)
