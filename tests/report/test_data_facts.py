"""The report's statements about the real data come from the tables the runs wrote."""

import pandas as pd

from hsmm_study.report.context import Context
from hsmm_study.report.runs import Run
from hsmm_study.report.sections import classifier_accuracy, data


def _hyperparameters_run(folder, n_train, n_test, variances, rate_hz=29.4):
    folder.mkdir()
    pd.DataFrame({"interaction": ["hand_wave", "handshake"], "n_states": [4, 4],
                  "reg": [0.01, 0.01], "n_train": n_train, "n_test": n_test}
                 ).to_csv(folder / "hyperparameters.csv", index=False)
    pd.DataFrame({"feature": ["x", "x_vel", "y", "y_vel"], "velocity": [False, True] * 2,
                  "variance": variances}).to_csv(folder / "feature_variance.csv", index=False)
    results = pd.DataFrame({"dataset": ["nuisi"], "interaction": ["hand_wave"],
                            "metric": ["n_states"], "value": [4.0]})
    config = {"dataset": {"name": "nuisi", "rate_hz": rate_hz},
              "features": {"velocity_units": "per_frame"}}
    return Run("hyperparameters", folder, results, {"config": config})


def _text(blocks):
    return " ".join(block.text for block in blocks)


def test_method_text_counts_the_demonstrations_the_run_counted(tmp_path):
    run = _hyperparameters_run(tmp_path / "a", n_train=[5, 12], n_test=[2, 4],
                               variances=[0.03, 2e-4, 0.05, 7e-4], rate_hz=25.0)
    text = _text(data.method_text(Context({"hyperparameters": [run]}, tmp_path / "out")))
    assert "at 25 Hz; 17 training / 6 test demonstrations, 5-12 training per interaction" in text
    assert "NuiSI has only 5-12 per interaction, so a batch of 15" in text
    assert "29.4" not in text and "33 training" not in text


def test_without_the_run_the_text_states_no_counts(tmp_path):
    text = _text(data.method_text(Context({}, tmp_path / "out")))
    assert "Nuitrack skeletons far fewer demonstrations than the paper's" in text
    assert "NuiSI has far fewer per interaction" in text
    intro = _text(classifier_accuracy.intro(Context({}, tmp_path / "out")))
    assert "can dwarf the variance of the velocity features." in intro


def test_classifier_intro_quotes_the_feature_variances(tmp_path):
    run = _hyperparameters_run(tmp_path / "a", n_train=[7, 9], n_test=[3, 2],
                               variances=[0.031, 2e-4, 0.052, 7.1e-4])
    intro = _text(classifier_accuracy.intro(Context({"hyperparameters": [run]}, tmp_path)))
    assert ("dwarfs the variance of the velocity features (on NuiSI at most 0.00071 (m/frame)² "
            "per velocity dimension, against 0.031-0.052 m² for the positions)") in intro
