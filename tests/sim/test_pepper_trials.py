"""The pepper_trials experiment end to end on small synthetic data."""

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from hsmm_study.config import ModelConfig
from hsmm_study.config_rules import validate_config
from hsmm_study.data import SyntheticDatasetConfig
from hsmm_study.experiments import pepper_trials
from hsmm_study.experiments.pepper_trials import TIDY_COLUMNS
from hsmm_study.sim import statistics as sim_statistics
from hsmm_study.sim.config import CONTROLLERS, PepperTrialsConfig
from hsmm_study.sim.metrics import CONDITIONAL_METRICS, CONTACT_METRICS, METRIC_NAMES


def _cfg(**sim):
    settings = dict(
        max_seconds=2.5,
        max_test_demos=1,
        height_offsets=[0.0, -0.55],
        main_placement="configured",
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


@pytest.mark.slow
def test_every_controller_runs_on_every_test_demo_at_both_heights(outcome):
    results, _ = outcome
    assert list(results.columns) == TIDY_COLUMNS
    trials = results.groupby(["interaction", "demo", "controller", "height_offset"]).size()
    assert len(trials) == 2 * 1 * len(CONTROLLERS) * 2
    assert set(results["controller"]) == set(CONTROLLERS)
    assert "model" not in results.columns  # the controller column names what is compared
    assert (results["seed"] == 3).all() and results["run_id"].nunique() == 1
    assert np.isfinite(results["value"]).all()
    assert set(METRIC_NAMES) - set(results["metric"]) <= set(CONDITIONAL_METRICS)
    assert set(results["human_distance"]) == {0.85}


@pytest.mark.slow
def test_the_cli_summary_of_a_run_is_its_key_metrics(outcome):
    """The CLI prints summary_table(entry, results, unit): the entry's summary takes the
    dataset's unit as its second argument (a summary taking metrics there failed)."""
    from hsmm_study.experiments.jobs import summary_table

    results, _ = outcome
    table = summary_table(pepper_trials.EXPERIMENT, results, "m")
    assert len(table) == results.groupby(["height_offset", "interaction", "controller"]).ngroups
    assert {"controller", "interaction", "n_demos"} <= set(table.columns)


@pytest.mark.slow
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


@pytest.mark.slow
def test_placement_tests_and_clipping_tables_are_written(outcome):
    _, out = outcome
    tests = pd.read_csv(out / "placement_tests.csv")
    assert {"height_offset", "human_distance", "scope", "metric", "A", "B", "n", "T",
            "p_val", "W_val", "p_val_wilcoxon", "p_holm", "winner"} <= set(tests.columns)
    assert set(tests["scope"]) == {"handshake", "rocket_fist_bump", "contact_interactions"}
    assert set(zip(tests["A"], tests["B"], strict=True)) == set(sim_statistics.PAIRS)
    clipping = pd.read_csv(out / "retarget_clipping.csv")
    assert set(clipping["joint"]) == {"RShoulderPitch", "RShoulderRoll", "RElbowYaw",
                                      "RElbowRoll", "any"}
    assert clipping["clipped_fraction"].between(0, 1).all()
    for metric in sim_statistics.TEST_METRICS:
        assert (out / f"placement_{metric}.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_reach_tables_and_figure_are_written(outcome):
    results, out = outcome
    reach = pd.read_csv(out / "reach_feasibility.csv")
    pooled = reach[reach["demo"] == pepper_trials.POOLED_DEMOS]
    assert set(zip(pooled["height_offset"], pooled["human_distance"], strict=True)) == {
        (0.0, 0.85), (-0.55, 0.85)}
    assert pooled["reach_feasibility"].between(0, 1).all()
    assert pooled.loc[pooled["main"], "height_offset"].tolist() == [0.0]
    per_demo = reach[reach["demo"] != pepper_trials.POOLED_DEMOS]
    rows = results[results["metric"] == "reach_feasibility"]
    # every trial of a contact interaction carries its demonstration's feasibility
    assert len(rows) == len(per_demo) * len(CONTROLLERS)
    merged = rows.merge(per_demo, on=["height_offset", "human_distance", "demo"])
    assert np.allclose(merged["value"], merged["reach_feasibility"])
    summary = pd.read_csv(out / "summary.csv")
    assert {"reach_feasibility", "sparc", "contact_reached_whole_trial"} <= set(summary)
    assert (out / "placement_reach_feasibility.png").read_bytes()[:4] == b"\x89PNG"
    assert not (out / "placement_derivation.csv").exists()  # main_placement=configured


@pytest.mark.slow
def test_the_main_placement_is_derived_from_reach(tmp_path):
    cfg = _cfg(main_placement="reach", figures=False, controllers=["hard_coded"])
    results = pepper_trials.run(cfg, tmp_path)
    numbers = pd.read_csv(tmp_path / "placement_derivation.csv").set_index("quantity")["value"]
    main = (numbers["main_height_offset"], numbers["main_distance"])
    reach = pd.read_csv(tmp_path / "reach_feasibility.csv")
    pooled = reach[reach["demo"] == pepper_trials.POOLED_DEMOS]
    assert tuple(pooled.loc[pooled["main"], ["height_offset", "human_distance"]].iloc[0]) == main
    # the sweep: the configured heights and distance plus the derived main's
    placements = set(zip(results["height_offset"], results["human_distance"], strict=True))
    assert placements == {(h, d) for h in {0.0, -0.55, main[0]} for d in {0.85, main[1]}}
    candidates = pd.read_csv(tmp_path / "placement_candidates.csv")
    assert candidates["reach_feasibility_grid"].max() <= numbers["main_reach_feasibility"]


def test_paired_tests_pick_the_winner():
    rows = []
    for demo, (a, b) in enumerate([(0.1, 0.3), (0.12, 0.35), (0.09, 0.31), (0.11, 0.29)]):
        for controller, value in (("hsmm_ik", a), ("hard_coded", b)):
            rows.append({"interaction": "handshake", "demo": f"d{demo}", "metric":
                         "distance_mean", "value": value, "controller": controller,
                         "height_offset": 0.0, "human_distance": 0.85})
    table = sim_statistics.placement_tests(pd.DataFrame(rows), pairs=[("hsmm_ik", "hard_coded")])
    row = table[table["scope"] == "handshake"].iloc[0]
    assert row["n"] == 4 and row["mean_diff"] == pytest.approx(-0.2075)
    assert row["p_val"] < 0.001 and row["p_val_wilcoxon"] == pytest.approx(0.125)
    assert row["winner"] == "hsmm_ik"


def test_holm_is_statsmodels_holm_bitwise(monkeypatch):
    import gc

    from statsmodels.stats.multitest import multipletests

    monkeypatch.setattr(gc, "collect", lambda generation=2: 0)  # its Holm collects each call

    rng = np.random.default_rng(3)
    cases = [np.array([0.01]), np.array([0.04, 0.04, 0.2, 0.04]), np.array([0.3, 0.9, 0.6]),
             *(rng.uniform(0, 1, n) ** 3 for n in (2, 5, 17, 64)),
             rng.choice([1e-4, 0.02, 0.5], size=30)]
    for p in cases:
        expected = multipletests(p, method="holm")[1]
        assert np.array_equal(sim_statistics.holm(p), expected), p
        assert np.array_equal(sim_statistics.holm(list(p)), expected)


def test_the_hand_wave_gets_no_contact_metrics(tmp_path):
    cfg = _cfg(figures=False, height_offsets=[0.0], controllers=["hard_coded"])
    cfg.dataset.interactions = ["hand_wave"]
    results = pepper_trials.run(cfg, tmp_path)
    assert not set(results["metric"]) & set(CONTACT_METRICS)


@pytest.mark.slow
def test_same_seed_gives_the_same_results(outcome, tmp_path):
    results, _ = outcome
    again = pepper_trials.run(_cfg(figures=False), tmp_path)
    keep = ~results["metric"].str.startswith("compute")
    pd.testing.assert_series_equal(
        results.loc[keep, "value"].reset_index(drop=True),
        again.loc[~again["metric"].str.startswith("compute"), "value"].reset_index(drop=True),
    )


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"distance": -0.85}, r"sim\.distance must be in \[0\.3, 3\] m .*found -0\.85"),
        ({"distance": 0.0}, r"sim\.distance must be in \[0\.3, 3\] m .*found 0\.0"),
        ({"distances": [0.85, 0.0]}, r"sim\.distances\[1\] must be in \[0\.3, 3\] m"),
        ({"collar_height": -1.0}, r"sim\.collar_height must be in \[0\.5, 2\.2\] m"),
        ({"contact_distance": -0.1}, r"sim\.contact_distance must be in \[0\.001, 1\] m"),
        ({"physics_rate_hz": 80.0},
         r"sim\.physics_rate_hz must be >= sim\.control_rate_hz \(100 Hz\)"),
        ({"control_rate_hz": 1.0}, r"sim\.control_rate_hz must be in \[10, 1000\] Hz"),
        ({"height_offsets": []}, r"sim\.height_offsets must list at least one"),
        ({"height_offsets": [0.0, -1.2]},
         r"sim\.height_offsets\[1\] must keep collar_height \+ offset in \[0\.5, 2\.2\]"),
        ({"jerk_cutoff_hz": 200.0}, r"sim\.jerk_cutoff_hz must be in \(0, 120\) Hz"),
        ({"max_test_demos": 0}, r"sim\.max_test_demos must be >= 1"),
        ({"reach_tolerance": 0.5}, r"sim\.reach_tolerance must be in \[0\.001, 0\.2\] m"),
        ({"ik_min_contact_weight": 0.0}, r"sim\.ik_min_contact_weight must be in \(0, 1\]"),
        ({"urdf": "no/such/pepper.urdf"}, r"sim\.urdf: the robot model file .* does not exist"),
        ({"hand_link": "RForeArm"}, r"sim\.hand_link: 'RForeArm' is not a link of the right "
                                    r"hand .*\['r_hand', 'r_palm', 'r_wrist'\]"),
        ({"controllers": []}, r"sim\.controllers must list at least one controller"),
        ({"max_seconds": 0.02}, r"sim\.max_seconds=0\.02 with sim\.control_rate_hz=100: .*"
                                r"gives 2 control steps; need >= 5"),
    ],
)
def test_bad_sim_values_fail_before_any_fit(override, message, tmp_path, monkeypatch):
    def no_fit(*args, **kwargs):
        raise AssertionError("a model was fitted before the sim config was checked")

    monkeypatch.setattr(pepper_trials, "_fit", no_fit)
    with pytest.raises(ValueError, match=message):
        cfg = _cfg(**override)
        validate_config(cfg)  # the job's one check (run_job), before the experiment runs
        pepper_trials.run(cfg, tmp_path)


def test_an_untyped_sim_node_is_a_type_error(tmp_path):
    # a misspelt key or controller fails at composition (tests/test_cli_errors.py)
    cfg = _cfg()
    cfg.sim = OmegaConf.create({"controllers": ["hsmm"]})
    with pytest.raises(TypeError, match="sim must be typed by PepperTrialsConfig"):
        pepper_trials.run(cfg, tmp_path)


def test_hydra_composes_the_experiment_and_rejects_a_misspelt_key():
    from hydra import compose

    from tests.runs import hydra_context

    with hydra_context():
        cfg = compose(
            config_name="config", overrides=["experiment=pepper_trials", "sim.height_offsets=[0.0]"]
        )
        assert cfg.experiment.name == "pepper_trials"
        assert list(cfg.sim.height_offsets) == [0.0]
        assert set(cfg.sim.keys()) == set(PepperTrialsConfig.__dataclass_fields__)
        other = compose(config_name="config", overrides=[
            "experiment=pepper_trials", "sim.urdf=some/pepper.urdf", "sim.hand_link=r_gripper"])
        assert other.sim.urdf == "some/pepper.urdf" and other.sim.hand_link == "r_gripper"
        with pytest.raises(Exception, match="contrl_rate_hz"):
            compose(
                config_name="config",
                overrides=["experiment=pepper_trials", "sim.contrl_rate_hz=30"],
            )
