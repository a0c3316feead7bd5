"""The pepper_trials experiment end to end on small synthetic data."""

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from hsmm_study.config import ModelConfig
from hsmm_study.data.config import SyntheticDatasetConfig
from hsmm_study.experiments import pepper_trials
from hsmm_study.experiments.pepper_trials import TIDY_COLUMNS
from hsmm_study.sim.config import CONTROLLERS, PepperTrialsConfig
from hsmm_study.sim.metrics import METRIC_NAMES


def _cfg(**sim):
    settings = dict(
        max_seconds=2.5,
        max_test_demos=1,
        height_offsets=[-0.55, 0.0],
        image_width=48,
        image_height=36,
        n_frames_in_strip=3,
    )
    settings.update(sim)
    return OmegaConf.create(
        {
            "seed": 3,
            "dataset": OmegaConf.structured(
                SyntheticDatasetConfig(
                    n_demos_per_interaction=3, interactions=["handshake", "rocket_fist_bump"]
                )
            ),
            "model": OmegaConf.structured(ModelConfig(n_states=3, n_iter=5)),
            "sim": OmegaConf.structured(PepperTrialsConfig(**settings)),
        }
    )


@pytest.fixture(scope="module")
def outcome(tmp_path_factory):
    out = tmp_path_factory.mktemp("pepper_trials")
    return pepper_trials.run(_cfg(), out), out


def test_every_controller_runs_on_every_test_demo_at_both_heights(outcome):
    results, _ = outcome
    assert list(results.columns) == TIDY_COLUMNS
    trials = results.groupby(["interaction", "demo", "controller", "height_offset"]).size()
    assert len(trials) == 2 * 1 * len(CONTROLLERS) * 2
    assert set(results["controller"]) == set(CONTROLLERS)
    assert set(results.loc[results["controller"] == "hard_coded", "model"]) == {"none"}
    assert set(results.loc[results["controller"] != "hard_coded", "model"]) == {"hsmm"}
    assert (results["seed"] == 3).all() and results["run_id"].nunique() == 1
    assert np.isfinite(results["value"]).all()
    assert set(results["metric"]) == set(METRIC_NAMES)


def test_tables_and_figures_are_written(outcome):
    results, out = outcome
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 2 * len(CONTROLLERS) * 2
    row = summary[
        (summary["interaction"] == "handshake")
        & (summary["controller"] == "hsmm_ik")
        & (summary["height_offset"] == 0.0)
    ]
    expected = results[
        (results["interaction"] == "handshake")
        & (results["controller"] == "hsmm_ik")
        & (results["height_offset"] == 0.0)
        & (results["metric"] == "distance_mean")
    ]["value"].mean()
    assert row["distance_mean"].item() == pytest.approx(expected)
    steps = pd.read_csv(out / "hand_distance.csv")
    assert set(steps["controller"]) == set(CONTROLLERS)
    assert steps.groupby(["demo", "controller", "height_offset"]).size().eq(250).all()
    for name in [*(f"frame_strip_{c}.png" for c in CONTROLLERS), "hand_distance.png"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_same_seed_gives_the_same_results(outcome, tmp_path):
    results, _ = outcome
    again = pepper_trials.run(_cfg(figures=False), tmp_path)
    keep = ~results["metric"].str.startswith("compute")
    pd.testing.assert_series_equal(
        results.loc[keep, "value"].reset_index(drop=True),
        again.loc[~again["metric"].str.startswith("compute"), "value"].reset_index(drop=True),
    )


def test_unknown_controller_and_sim_key_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown controller"):
        pepper_trials.run(_cfg(controllers=["hsmm", "magic"]), tmp_path)
    cfg = _cfg()
    cfg.sim = OmegaConf.create({"controlrate": 10})
    with pytest.raises(ValueError, match="unknown sim keys"):
        pepper_trials.run(cfg, tmp_path)


def test_hydra_composes_the_experiment_and_rejects_a_misspelt_key():
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from hsmm_study.config import CONF_DIR, register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            config_name="config", overrides=["experiment=pepper_trials", "sim.height_offsets=[0.0]"]
        )
        assert cfg.experiment.name == "pepper_trials"
        assert list(cfg.sim.height_offsets) == [0.0]
        assert set(cfg.sim.keys()) == set(PepperTrialsConfig.__dataclass_fields__)
        with pytest.raises(Exception, match="contrl_rate_hz"):
            compose(
                config_name="config",
                overrides=["experiment=pepper_trials", "sim.contrl_rate_hz=30"],
            )
    GlobalHydra.instance().clear()
