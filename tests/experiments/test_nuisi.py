"""The experiments on the real NuiSI data from ../shared/data (skipped when absent)."""

import pandas as pd
import pytest

from hsmm_study.experiments import classifier_accuracy, model_comparison, noise_test
from tests.conftest import shared_path
from tests.experiments.conftest import compose_config

pytestmark = [pytest.mark.shared_data, pytest.mark.slow]


def _nuisi(*overrides):
    root = shared_path("nuisi", "traj_data.npz").parent
    return compose_config(["dataset=nuisi", f"dataset.root={root}", "model.n_iter=10",
                           *overrides])


def test_hsmm_beats_the_mean_trajectory_on_nuisi(tmp_path):
    cfg = _nuisi("experiment=model_comparison", "repeats=2", "experiment.batch_size=6",
                 "experiment.approaches=[hsmm,hmm,mean_trajectory]")
    results = model_comparison.run(cfg, tmp_path)
    assert set(results["dataset"]) == {"nuisi"}
    assert set(results["interaction"]) == {"hand_wave", "handshake", "rocket_fist_bump",
                                           "parachute_fist_bump"}
    mse = (results[results["metric"] == "mse_position"]
           .pivot_table(index="interaction", columns="approach", values="value"))
    # per interaction, and by a wide margin on average (m² of the follower's wrist)
    assert (mse["hsmm"] < mse["mean_trajectory"]).all()
    assert mse["hsmm"].mean() < 0.6 * mse["mean_trajectory"].mean()
    table = pd.read_csv(tmp_path / "statistics.csv")
    assert table.loc[table["approach"] == "mean_trajectory", "p"].between(0, 1).all()


def test_classifier_accuracy_on_nuisi_rises_above_chance(tmp_path):
    cfg = _nuisi("experiment=classifier_accuracy", "repeats=1",
                 "experiment.fractions=[0.1,0.6]")
    results = classifier_accuracy.run(cfg, tmp_path)
    overall = results[(results["interaction"] == "overall") & (results["metric"] == "accuracy")]
    curve = overall.groupby(["classifier", "fraction"])["value"].mean().unstack()
    assert (curve[0.6] > 0.5).all()  # chance: 0.25; 11 test demonstrations
    n_test = results[(results["interaction"] == "overall") & (results["metric"] == "n_test")]
    assert set(n_test["value"]) == {11.0}


def test_noise_test_runs_on_nuisi(tmp_path):
    cfg = _nuisi("experiment=noise_test", "repeats=2",
                 "experiment.interactions=[handshake,rocket_fist_bump]")
    results = noise_test.run(cfg, tmp_path)
    assert set(results["approach"]) == {"hsmm", "hmm"}
    assert results["value"].gt(0).all()
    table = pd.read_csv(tmp_path / "statistics.csv")
    assert set(table["interaction"]) == {"handshake", "rocket_fist_bump", "average"}


def test_full_batches_on_nuisi_give_identical_repeats_and_undefined_tests(tmp_path, caplog):
    cfg = _nuisi("experiment=model_comparison", "repeats=2", "model.n_iter=3",
                 "experiment.approaches=[hsmm,mean_trajectory]",
                 "experiment.interactions=[rocket_fist_bump]")
    results = model_comparison.run(cfg, tmp_path)
    assert "every one of the 2 repeats trains on all of them" in caplog.text
    per_repeat = results.pivot_table(index="repeat", columns=["approach", "metric"], values="value")
    assert (per_repeat.nunique() == 1).all()
    table = pd.read_csv(tmp_path / "statistics.csv")
    assert table["p"].isna().all() and (table["sd"] == 0).all()


def test_regularisation_model_inspection_and_hyperparameters_on_nuisi(tmp_path):
    from hsmm_study.experiments import hyperparameters, model_inspection, regularisation

    reg = regularisation.run(_nuisi("experiment=regularisation", "repeats=1", "model.n_iter=5",
                                    "experiment.interactions=[handshake]"), tmp_path / "reg")
    jag = reg[reg["metric"] == "jaggedness"].set_index("reg")["value"]
    assert set(jag.index) == {1e-2, 1e-3, 1e-6} and (jag > 0).all()

    inspected = model_inspection.run(
        _nuisi("experiment=model_inspection", "experiment.interaction=rocket_fist_bump",
               "model.n_iter=5"), tmp_path / "inspect")
    ranks = inspected.loc[inspected["metric"] == "temporal_rank", "value"]
    assert sorted(ranks) == list(range(1, 9))

    table = hyperparameters.run(
        _nuisi("experiment=hyperparameters", "model.n_iter=5", "experiment.n_states_grid=[2,4]",
               "experiment.interactions=[parachute_fist_bump]"), tmp_path / "hyper")
    best = table.loc[table["metric"] == "best_n_states_heldout", "value"]
    assert set(best) <= {2.0, 4.0} and len(best) == 1
