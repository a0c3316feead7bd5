"""Every experiment end to end on tiny synthetic data, checking numbers, not just files."""


import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hsmm_study.data import observations
from hsmm_study.experiments import (
    classifier_accuracy,
    headline,
    hyperparameters,
    loading,
    model_comparison,
    model_inspection,
    noise_test,
    regularisation,
)
from hsmm_study.results import RESULT_COLUMNS, check_results
from tests.experiments.conftest import compose_config

INTERACTIONS = ["hand_wave", "handshake", "rocket_fist_bump", "parachute_fist_bump"]


def _welch(results, approach, against, metric, interaction):
    sel = (results["metric"] == metric) & (results["interaction"] == interaction)
    a = results.loc[sel & (results["approach"] == approach), "value"]
    b = results.loc[sel & (results["approach"] == against), "value"]
    return stats.ttest_ind(a, b, equal_var=False)


def _corrected_t(results, approach, against, metric, interaction, n_train, n_test):
    """Nadeau-Bengio's corrected t of the per-repeat differences, written out here."""
    sel = (results["metric"] == metric) & (results["interaction"] == interaction)
    a = results[sel & (results["approach"] == approach)].set_index("repeat")["value"]
    b = results[sel & (results["approach"] == against)].set_index("repeat")["value"]
    d = (a - b.loc[a.index]).to_numpy()
    t = d.mean() / np.sqrt((1 / d.size + n_test / n_train) * d.var(ddof=1))
    return t, 2 * stats.t.sf(abs(t), d.size - 1)


def _n_test(cfg, interaction):
    _, obs = loading.load_observations(cfg, velocity=True)
    return len(obs.test[interaction])


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    from tests.experiments.conftest import TINY

    # 6 training demos per interaction, batches of 4: the repeats differ (with one test demo
    # per interaction, as at 5 demos, the comparison rests on that one demo)
    cfg = compose_config([*TINY, "experiment=model_comparison", "repeats=3",
                          "dataset.n_demos_per_interaction=8", "model.n_iter=10",
                          "experiment.batch_size=4"])
    out = tmp_path_factory.mktemp("model_comparison")
    return cfg, out, model_comparison.run(cfg, out)


@pytest.mark.slow
def test_model_comparison_rows_and_hsmm_beats_the_mean_trajectory(comparison):
    cfg, out, results = comparison
    check_results(results)
    assert list(results.columns[: len(RESULT_COLUMNS)]) == list(RESULT_COLUMNS)
    assert set(results["seed"]) == {cfg.seed}
    # 3 repeats x 4 interactions x (4 approaches x 2 metrics + position_only's 1)
    assert len(results) == 3 * 4 * (4 * 2 + 1)
    assert set(results["approach"]) == {"hsmm", "position_only", "single_model", "hmm",
                                     "mean_trajectory"}
    assert not results.loc[results["approach"] == "position_only", "metric"].eq("mse_all").any()
    mse = results[results["metric"] == "mse_position"].groupby("approach")["value"].mean()
    assert mse["hsmm"] < mse["mean_trajectory"]
    assert (results["value"] > 0).all()


@pytest.mark.slow
def test_model_comparison_statistics_are_paired_corrected_tests_against_hsmm(comparison):
    cfg, out, results = comparison
    table = pd.read_csv(out / "statistics.csv")
    assert set(table["interaction"]) == {*INTERACTIONS, "average"}
    row = table[(table["approach"] == "hmm") & (table["interaction"] == "handshake")
                & (table["metric"] == "mse_position")].iloc[0]
    n_test = _n_test(cfg, "handshake")
    assert (row["n_train"], row["n_test"]) == (4, n_test)  # batch_size=4 of 6 training demos
    t, p = _corrected_t(results, "hmm", "hsmm", "mse_position", "handshake", 4, n_test)
    np.testing.assert_allclose([row["t"], row["p"], row["df"]], [t, p, 2], rtol=1e-10)
    assert row["significant"] == (p < 0.05)
    assert row["test"] == "corrected resampled t (Nadeau-Bengio)"
    assert row["ci_low"] < row["mean_diff"] < row["ci_high"]
    expected = _welch(results, "hmm", "hsmm", "mse_position", "handshake")
    np.testing.assert_allclose([row["t_welch"], row["p_welch"]],
                               [expected.statistic, expected.pvalue], rtol=1e-10)
    # the average row pools the interactions' designs
    avg_mt = table[(table["approach"] == "mean_trajectory") & (table["interaction"] == "average")
                   & (table["metric"] == "mse_position")].iloc[0]
    assert avg_mt["n_train"] == 4 * 4
    assert avg_mt["n_test"] == sum(_n_test(cfg, name) for name in INTERACTIONS)
    # the secondary test: per-demo errors of every approach, demo and repeat
    demos = pd.read_csv(out / "demo_errors.csv")
    assert avg_mt["n_demos"] == avg_mt["n_test"] and 0 < avg_mt["p_demos"] <= 1
    per = demos[(demos["metric"] == "mse_position") & (demos["interaction"] == "handshake")]
    assert len(per) == 3 * 5 * n_test  # repeats x approaches x test demos
    d = per.pivot_table(index=["demo", "repeat"], columns="approach", values="value")
    assert row["mean_diff_demos"] == pytest.approx((d["hmm"] - d["hsmm"]).mean(), rel=1e-10)
    values = results[(results["approach"] == "hmm") & (results["interaction"] == "handshake")
                     & (results["metric"] == "mse_position")]["value"]
    np.testing.assert_allclose([row["mean"], row["sd"], row["min"], row["max"]],
                               [values.mean(), values.std(ddof=1), values.min(), values.max()])
    # the average row of a repeat is the mean over the four interactions
    avg = table[(table["approach"] == "hsmm") & (table["interaction"] == "average")
                & (table["metric"] == "mse_position")].iloc[0]
    per_repeat = (results[(results["approach"] == "hsmm")
                          & (results["metric"] == "mse_position")]
                  .groupby("repeat")["value"].mean())
    np.testing.assert_allclose(avg["mean"], per_repeat.mean())
    assert table.loc[table["approach"] == "hsmm", "p"].isna().all()
    assert (out / "model_comparison.png").stat().st_size > 0


@pytest.mark.slow
def test_model_comparison_one_small_repeat_has_every_row_and_statistic(tiny_config, tmp_path):
    """The fast counterpart of the two tests on the ``comparison`` run (marked slow)."""
    cfg = tiny_config("experiment=model_comparison", "repeats=1", "model.n_iter=3")
    results = model_comparison.run(cfg, tmp_path)
    check_results(results)
    assert list(results.columns[: len(RESULT_COLUMNS)]) == list(RESULT_COLUMNS)
    assert len(results) == 1 * 4 * (4 * 2 + 1)
    assert set(results["approach"]) == {"hsmm", "position_only", "single_model", "hmm",
                                     "mean_trajectory"}
    assert not results.loc[results["approach"] == "position_only", "metric"].eq("mse_all").any()
    assert (results["value"] > 0).all()
    table = pd.read_csv(tmp_path / "statistics.csv")
    assert set(table["interaction"]) == {*INTERACTIONS, "average"}
    assert table.loc[table["approach"] == "hsmm", "p"].isna().all()
    assert (tmp_path / "model_comparison.png").stat().st_size > 0


@pytest.mark.slow
def test_classifier_accuracy_rises_from_chance_with_more_observed_steps(tiny_config, tmp_path):
    cfg = tiny_config("experiment=classifier_accuracy", "dataset.n_demos_per_interaction=10",
                      "experiment.fractions=[0.05,0.6]")
    results = classifier_accuracy.run(cfg, tmp_path)
    overall = results[(results["interaction"] == "overall") & (results["metric"] == "accuracy")]
    curve = overall.groupby(["classifier", "fraction"])["value"].mean().unstack()
    assert set(curve.index) == {"majority_vote", "log_likelihood"}
    assert (curve[0.6] > curve[0.05]).all()
    assert (curve[0.6] >= 0.75).all()  # chance is 0.25 with four interactions
    # accuracy is n_correct / n_test, and 'overall' sums the interactions (2 test demos each)
    wide = results.pivot_table(index=["repeat", "classifier", "fraction", "interaction"],
                               columns="metric", values="value")
    np.testing.assert_allclose(wide["accuracy"], wide["n_correct"] / wide["n_test"])
    assert (wide.xs("overall", level="interaction")["n_test"] == 8).all()
    table = pd.read_csv(tmp_path / "accuracy.csv")
    assert set(table["fraction"]) == {0.05, 0.6}
    overall_ci = table[table["interaction"] == "overall"]
    assert (overall_ci["n_demos"] == 8).all()
    assert ((overall_ci["ci_low"] <= overall_ci["mean"])
            & (overall_ci["mean"] <= overall_ci["ci_high"])).all()
    # the confusion matrix pools every decision: repeats x test demos per classifier and part
    confusion = pd.read_csv(tmp_path / "confusion.csv")
    decisions = pd.read_csv(tmp_path / "decisions.csv")
    counts = confusion.groupby(["classifier", "observed_percent"])["count"].sum()
    assert (counts == cfg.repeats * 8).all() and len(counts) == 2 * 2
    assert len(decisions) == cfg.repeats * 8 * 2 * 2
    diagonal = confusion[confusion["true"] == confusion["predicted"]]
    correct = diagonal.groupby(["classifier", "observed_percent"])["count"].sum()
    n_correct = wide.xs("overall", level="interaction").groupby(["classifier", "fraction"])[
        "n_correct"].sum()
    np.testing.assert_allclose(correct.sort_index().to_numpy(),
                               n_correct.sort_index().to_numpy())
    for figure in ("classifier_accuracy", "classifier_accuracy_per_interaction", "confusion"):
        assert (tmp_path / f"{figure}.png").stat().st_size > 0


@pytest.mark.slow
def test_classifier_accuracy_runs_on_leader_only_observations(tiny_config, tmp_path):
    cfg = tiny_config("experiment=classifier_accuracy", "features.follower_joints=[]",
                      "repeats=1", "experiment.fractions=[0.5]",
                      "experiment.classifiers=[log_likelihood]")
    results = classifier_accuracy.run(cfg, tmp_path)
    assert set(results["classifier"]) == {"log_likelihood"}
    assert results["value"].between(0, 4).all()


@pytest.mark.slow
def test_noise_test_compares_hsmm_and_hmm_with_a_t_test(tiny_config, tmp_path):
    cfg = tiny_config("experiment=noise_test", "repeats=3")
    results = noise_test.run(cfg, tmp_path)
    assert set(results["approach"]) == {"hsmm", "hmm"}
    assert len(results) == 3 * 4 * 2 * 2
    table = pd.read_csv(tmp_path / "statistics.csv")
    row = table[(table["approach"] == "hmm") & (table["interaction"] == "rocket_fist_bump")
                & (table["metric"] == "mse_position")].iloc[0]
    # 5 demos: 4 train (all of them in every batch, but the noise differs), 1 test
    n_test = _n_test(cfg, "rocket_fist_bump")
    t, p = _corrected_t(results, "hmm", "hsmm", "mse_position", "rocket_fist_bump", 4, n_test)
    np.testing.assert_allclose([row["t"], row["p"]], [t, p], rtol=1e-10)
    expected = _welch(results, "hmm", "hsmm", "mse_position", "rocket_fist_bump")
    np.testing.assert_allclose([row["t_welch"], row["p_welch"]],
                               [expected.statistic, expected.pvalue], rtol=1e-10)
    assert (tmp_path / "noise_test.png").stat().st_size > 0
    assert (tmp_path / "noise_test_example.png").stat().st_size > 0


def test_replace_leader_keeps_the_follower_and_draws_noise_with_the_given_moments():
    obs = observations.Observations({}, {}, {}, np.array([0, 1]), np.array([2]),
                                    np.array([0]), ("l0", "l1", "f"))
    rng = np.random.default_rng(3)
    seq = np.column_stack([np.zeros(4000), np.ones(4000), np.arange(4000.0)])
    (noisy,) = noise_test.replace_leader([seq], obs, np.array([1.0, -2.0]),
                                         np.array([0.5, 3.0]), rng)
    np.testing.assert_array_equal(noisy[:, 2], seq[:, 2])
    np.testing.assert_allclose(noisy[:, :2].mean(axis=0), [1.0, -2.0], atol=0.15)
    np.testing.assert_allclose(noisy[:, :2].std(axis=0), [0.5, 3.0], rtol=0.05)
    assert abs(np.corrcoef(noisy[:, 0], seq[:, 2])[0, 1]) < 0.1


@pytest.mark.slow
def test_regularisation_measures_error_and_jaggedness_per_reg(tiny_config, tmp_path):
    cfg = tiny_config("experiment=regularisation", "repeats=1")
    results = regularisation.run(cfg, tmp_path)
    assert sorted(results["reg"].unique()) == [1e-6, 1e-3, 1e-2]
    jag = results[results["metric"] == "jaggedness"]
    truth = results[results["metric"] == "jaggedness_truth"]
    assert (jag["value"] > 0).all() and truth["value"].nunique() == 4  # one per interaction
    table = pd.read_csv(tmp_path / "statistics.csv")
    assert set(table["against"]) == {1e-2}  # the first of experiment.regs
    assert table.loc[table["reg"] == 1e-2, "mean_diff"].isna().all()
    row = table[(table["reg"] == 1e-6) & (table["metric"] == "mse_position")
                & (table["interaction"] == "handshake")].iloc[0]
    values = results[(results["metric"] == "mse_position")
                     & (results["interaction"] == "handshake")].set_index("reg")["value"]
    assert row["mean_diff"] == pytest.approx(values.loc[1e-6] - values.loc[1e-2], rel=1e-12)
    assert np.isnan(row["p"])  # one repeat: the test is undefined
    assert (tmp_path / "regularisation.png").stat().st_size > 0


@pytest.mark.slow
def test_model_inspection_orders_states_and_writes_its_tables(tiny_config, tmp_path):
    cfg = tiny_config("experiment=model_inspection", "experiment.interaction=rocket_fist_bump")
    results = model_inspection.run(cfg, tmp_path)
    ranks = results.loc[results["metric"] == "temporal_rank", "value"]
    assert sorted(ranks) == list(np.arange(1.0, 9.0))  # rocket: 8 states
    transitions = pd.read_csv(tmp_path / "transition_matrix.csv").set_index("from_state")
    np.testing.assert_allclose(transitions.sum(axis=1), 1.0, atol=1e-8)
    durations = pd.read_csv(tmp_path / "durations.csv").drop(columns="duration_frames")
    np.testing.assert_allclose(durations.sum(axis=0), 1.0, atol=1e-8)
    means = results[results["metric"] == "mean_duration_frames"].set_index("state")["value"]
    pmf = durations.to_numpy().T  # columns are states in temporal order
    d = np.arange(1, pmf.shape[1] + 1)
    order = results[results["metric"] == "temporal_rank"].sort_values("value")["state"]
    np.testing.assert_allclose(means.loc[order.to_numpy()].to_numpy(), pmf @ d)
    assert (tmp_path / "model_inspection.png").stat().st_size > 0


@pytest.mark.slow
def test_hyperparameters_table_and_selected_states_from_scores(tiny_config, tmp_path):
    cfg = tiny_config("experiment=hyperparameters", "experiment.n_states_grid=[2,3]",
                      "experiment.interactions=[handshake,rocket_fist_bump]")
    results = hyperparameters.run(cfg, tmp_path)
    table = pd.read_csv(tmp_path / "hyperparameters.csv").set_index("interaction")
    assert table.loc["rocket_fist_bump", "n_states"] == 8
    assert table.loc["handshake", "reg"] == pytest.approx(1e-2)
    bic = results[results["metric"] == "bic"]
    for name, block in bic.groupby("interaction"):
        assert sorted(block["n_states"]) == [2, 3]
        best = block.loc[block["value"].idxmin(), "n_states"]
        assert table.loc[name, "best_n_states_bic"] == best
    assert (tmp_path / "selection_scores.png").stat().st_size > 0


@pytest.mark.slow
def test_headline_runs_its_experiments_into_sub_folders(tiny_config, tmp_path):
    cfg = tiny_config("repeats=1", "experiment.experiments=[classifier_accuracy,noise_test]")
    results = headline.run(cfg, tmp_path)
    assert set(results["experiment"]) == {"classifier_accuracy", "noise_test"}
    assert (tmp_path / "noise_test" / "statistics.csv").is_file()
    lines = headline.summary(results, "m")
    assert {"experiment", "quantity", "value"} <= set(lines.columns)
    # the labels follow the dataset's unit: a tidy file in millimetres reads mm²
    in_mm = headline.summary(results, "mm")["quantity"]
    assert in_mm.str.contains("mm²").sum() == lines["quantity"].str.contains("m²").sum() > 0
    assert not in_mm.str.contains(r"\(m²\)").any()
    hsmm = lines[lines["quantity"] == "hsmm: position MSE (m²)"]["value"].iloc[0]
    expected = results[(results["experiment"] == "noise_test") & (results["approach"] == "hsmm")
                       & (results["metric"] == "mse_position")]["value"].mean()
    np.testing.assert_allclose(hsmm, expected)
    by_quantity = lines.set_index("quantity")["value"]
    hmm = by_quantity["hmm: position MSE (m²)"]
    name = "hmm - hsmm: position MSE (m²) difference"
    np.testing.assert_allclose(by_quantity[name], hmm - hsmm, rtol=1e-10)
    assert np.isnan(by_quantity[f"{name}: corrected resampled t p"])  # one repeat: undefined
    assert f"{name}: Welch t p (paper's protocol)" in by_quantity.index


@pytest.mark.slow
def test_classifier_accuracy_on_leader_only_tidy_recordings(tmp_path):
    """The README's example: a tidy CSV of someone's own leader-only recordings."""
    from hsmm_study.data import generate_synthetic
    from hsmm_study.data.tidy import to_tidy_frame

    frame = to_tidy_frame(generate_synthetic(5, random_state=4))
    hand = {f"leader_right_wrist_{a}": f"hand_{a}" for a in "xyz"}
    frame = frame[["demo_id", "interaction", "split", "frame", *hand]].rename(columns=hand)
    path = tmp_path / "recordings.csv"
    frame.to_csv(path, index=False)
    cfg = compose_config(["experiment=classifier_accuracy", "dataset=tidy",
                          f"dataset.path={path}", "dataset.leader=[hand_x,hand_y,hand_z]",
                          "dataset.follower=[]", "dataset.rate_hz=30", "repeats=1",
                          "model.n_iter=6", "experiment.fractions=[0.3,1.0]"])
    results = classifier_accuracy.run(cfg, tmp_path)
    assert set(results["dataset"]) == {"tidy"}
    overall = results[(results["interaction"] == "overall") & (results["metric"] == "n_test")]
    assert set(overall["value"]) == {4.0}
    accuracy = results[(results["interaction"] == "overall") & (results["metric"] == "accuracy")]
    assert accuracy.groupby("fraction")["value"].mean()[1.0] > 0.25


@pytest.mark.slow
def test_results_do_not_depend_on_n_jobs(tmp_path):
    runs = []
    for n_jobs in (1, 2):
        cfg = compose_config(["dataset.n_demos_per_interaction=5", "model.n_iter=4",
                              "experiment=noise_test", "repeats=2", f"n_jobs={n_jobs}",
                              "experiment.interactions=[handshake]"])
        runs.append(noise_test.run(cfg, tmp_path / str(n_jobs)))
    # run_id hashes the config without n_jobs, so whole tables are equal
    pd.testing.assert_frame_equal(runs[0], runs[1])


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ["model_comparison", "noise_test"])
def test_a_misspelt_model_kind_fails_even_where_the_approaches_are_fixed(
    tiny_config, tmp_path, experiment, monkeypatch, capsys
):
    # model.kind is an Enum field: the config does not compose, and the CLI's error line
    # names the key, the allowed kinds and the value
    from hydra.errors import ConfigCompositionException

    from tests.cli_runs import run_cli

    with pytest.raises(ConfigCompositionException):
        tiny_config(f"experiment={experiment}", "model.kind=hsm")
    assert run_cli(monkeypatch, capsys, f"experiment={experiment}", "model.kind=hsm") == (
        2, ["error: config key model.kind must be one of ['hsmm', 'hmm'], found 'hsm'"])
