"""The analysis entry points: files written, the Hydra experiment, and the figures."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from hsmm_study.config_rules import validate_config  # noqa: E402
from hsmm_study.experiments import study_analysis  # noqa: E402
from hsmm_study.plotting import study as plot_study  # noqa: E402
from hsmm_study.results import check_results  # noqa: E402
from hsmm_study.study import statistics as S  # noqa: E402
from hsmm_study.study.config import StudyConfig  # noqa: E402
from hsmm_study.study.pipeline import analyse, analyse_files  # noqa: E402
from hsmm_study.study.simulate import simulate_study, write_study  # noqa: E402
from hsmm_study.study.validation import validate_study  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:The inplace keyword")
REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "study" / "simulated"
TABLES = ("descriptives", "anova", "pairwise", "nonparametric", "would_repeat",
          "would_repeat_tests", "demographics", "exclusions")


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    sim = simulate_study(8, effects={"hsmm": 1.2}, n_excluded=1, random_state=4)
    write_study(sim, folder, command="test fixture", seed=4)
    return folder


@pytest.fixture(scope="module")
def complete_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("complete")
    write_study(simulate_study(6, random_state=8), folder, command="test fixture", seed=8)
    return folder


@pytest.mark.slow
def test_analyse_writes_every_table_and_figure(study_dir, tmp_path):
    out = tmp_path / "out"
    results = analyse_files(study_dir / "ratings.csv", out, repeat=study_dir / "repeat.csv",
                            participants=study_dir / "participants.csv",
                            scales={"social": ["friendliness", "connection"]},
                            mixed_between="interaction")
    names = {p.name for p in out.iterdir()}
    for table in (*TABLES, "mixed_anova", "cronbach_alpha"):
        assert f"{table}.csv" in names
        written = pd.read_csv(out / f"{table}.csv", keep_default_na=False)
        assert len(written) == len(getattr(results, table))
    assert {"item_means.png", "would_repeat.png", "likert.png"} <= names
    assert not [n for n in names if n.startswith(".")]  # no temporary files left
    anova = pd.read_csv(out / "anova.csv")
    assert len(anova) == 7 and (anova["p_unc"] < 0.05).all()
    exclusions = pd.read_csv(out / "exclusions.csv")
    assert exclusions["participant"].tolist() == ["P09"]
    assert (pd.read_csv(out / "descriptives.csv")["n"] == 8).all()


def test_the_study_file_names_are_the_result_tables_and_the_experiments_entry():
    """One list of the study's tables: one file per StudyResults table, and the experiment
    entry (and so the report) names the same files."""
    import dataclasses

    from hsmm_study.study import pipeline

    tables = [f.name for f in dataclasses.fields(pipeline.StudyResults) if f.name != "files"]
    assert sorted(Path(name).stem for name in pipeline.TABLES) == sorted(tables)
    assert study_analysis.EXPERIMENT.tables == pipeline.TABLES
    assert study_analysis.EXPERIMENT.figures == pipeline.FIGURES


def test_without_participants_file_an_excluded_participant_is_an_error(study_dir, tmp_path):
    with pytest.raises(ValueError, match="participant 'P09' has no rating for"):
        analyse_files(study_dir / "ratings.csv", tmp_path)


@pytest.mark.slow
def test_optional_inputs_and_figures_are_skipped(complete_dir, tmp_path):
    results = analyse_files(complete_dir / "ratings.csv", tmp_path, likert=False)
    names = {p.name for p in tmp_path.iterdir()}
    assert "would_repeat.csv" not in names and "demographics.csv" not in names
    assert "likert.png" not in names and "item_means.png" in names
    assert results.would_repeat is None and results.exclusions.empty


@pytest.mark.slow
def test_five_point_scale_end_to_end(tmp_path):
    sim = simulate_study(6, scale_min=1, scale_max=5, random_state=9)
    study = validate_study(sim.ratings, sim.repeat, sim.participants, scale_min=1, scale_max=5)
    results = analyse(study, tmp_path, likert=False)
    assert results.descriptives["mean"].between(1, 5).all()
    with pytest.raises(ValueError, match="outside the scale 1..4"):
        validate_study(sim.ratings[sim.ratings["rating"] == 5], scale_min=1, scale_max=4)


@pytest.mark.slow
def test_run_with_omegaconf_on_the_shipped_example(tmp_path, monkeypatch, caplog):
    monkeypatch.chdir(REPO)
    cfg = OmegaConf.create({"seed": 7, "study": OmegaConf.structured(
        StudyConfig(mixed_between="interaction"))})
    table = study_analysis.run(cfg, tmp_path)
    assert any("SIMULATED" in r.getMessage() and r.levelname == "WARNING"
               for r in caplog.records)
    check_results(table)
    assert list(table.columns[:7]) == ["run_id", "seed", "dataset", "interaction", "metric",
                                       "value", "item"]
    assert (table["seed"] == 7).all() and (table["dataset"] == "user_study").all()
    anova = pd.read_csv(tmp_path / "anova.csv").set_index("item")
    f_rows = table[(table["analysis"] == "rm_anova") & (table["metric"] == "F")]
    assert dict(zip(f_rows["item"], f_rows["value"], strict=True)) == pytest.approx(
        anova["F"].to_dict())
    summary = study_analysis.summary(table)
    assert list(summary["item"]) == list(anova.index)
    assert summary["F"].tolist() == pytest.approx(anova["F"].tolist())
    assert set(table["analysis"]) >= {"descriptives", "pairwise_ttest", "wilcoxon",
                                      "friedman", "mixed_anova", "would_repeat", "mcnemar"}
    assert pd.read_csv(tmp_path / "exclusions.csv")["participant"].tolist() == ["P15"]
    counts = table[table["analysis"] == "participants"].set_index("metric")["value"]
    assert counts.to_dict() == {"n_included": 14.0, "n_excluded": 1.0}


@pytest.mark.slow
def test_run_auto_and_explicit_companions(complete_dir, tmp_path):
    cfg = OmegaConf.structured(StudyConfig(
        ratings=str(complete_dir / "ratings.csv"), participants=None))
    study_analysis.run(cfg, tmp_path)
    assert study_analysis.is_simulated(complete_dir / "ratings.csv")
    assert not study_analysis.is_simulated(REPO / "examples/study/templates/ratings.csv")
    names = {p.name for p in tmp_path.iterdir()}
    assert "would_repeat.csv" in names and "demographics.csv" not in names


def test_run_reports_validation_problems(tmp_path):
    bad = tmp_path / "ratings.csv"
    bad.write_text("participant,interaction,condition,trial,item,rating\n"
                   "P1,handshake,a,1,fun,9\n")
    cfg = OmegaConf.structured(StudyConfig(ratings=str(bad)))
    with pytest.raises(ValueError, match="line 2: rating '9' is outside the scale"):
        study_analysis.run(cfg, tmp_path / "out")


@pytest.mark.slow
def test_hydra_composes_the_study_group():
    from hydra import compose

    from tests.runs import hydra_context

    with hydra_context():
        # the dataset group belongs to another layer; the study needs none
        cfg = compose(config_name="config", overrides=[
            "~dataset", "experiment=study_analysis", "study.scale_max=5",
            "study.ratings=x.csv"])
        assert cfg.experiment.name == "study_analysis"
        assert cfg.study.scale_max == 5 and cfg.study.ratings == "x.csv"
        default = OmegaConf.to_container(OmegaConf.structured(StudyConfig()))
        assert set(cfg.study.keys()) == set(default)
        with pytest.raises(Exception, match="scale_maxx"):
            compose(config_name="config", overrides=["~dataset", "experiment=study_analysis",
                                                     "study.scale_maxx=5"])
        three = compose(config_name="config", overrides=[
            "~dataset", "experiment=study_analysis", "study.anova_ss_type=3"])
        assert cfg.study.anova_ss_type == 2 and three.study.anova_ss_type == 3
        bad = compose(config_name="config", overrides=[
            "~dataset", "experiment=study_analysis", "study.anova_ss_type=1"])
        with pytest.raises(ValueError, match="study.anova_ss_type must be 2 or 3.*found 1"):
            validate_config(bad)


def test_plot_item_means_marks_significant_pairs():
    sim = simulate_study(12, item_effects={"fun": {"hsmm": 2.0}}, random_state=5)
    means = S.participant_means(sim.ratings)
    desc, pairwise = S.descriptives(means), S.pairwise_ttests(means)
    ax = plot_study.plot_item_means(desc, pairwise, scale=(1, 7))
    marks = [t.get_text() for t in ax.texts]
    significant = int((pairwise["p_corr"] < 0.05).sum())
    assert significant >= 1 and len([m for m in marks if m.startswith("*")]) == significant
    assert len(ax.patches) == len(desc)  # one bar per item x condition
    heights = sorted(round(p.get_height(), 9) for p in ax.patches)
    assert heights == sorted(round(v, 9) for v in desc["mean"])
    plt.close("all")


def test_plot_would_repeat_and_likert():
    sim = simulate_study(5, random_state=6)
    study = validate_study(sim.ratings, sim.repeat, sim.participants)
    counts = S.would_repeat_counts(study.repeat)
    ax = plot_study.plot_would_repeat(counts)
    yes_bars = ax.patches[:len(counts)]
    assert [b.get_height() for b in yes_bars] == counts["n_yes"].tolist()
    assert [t.get_text() for t in ax.texts] == [f"{r.n_yes}/{r.n}" for r in
                                                 counts.itertuples()]
    fig, ax = plt.subplots()
    assert plot_study.plot_likert_stacked(study.ratings, 1, 7, ax=ax) is ax
    rows = len(study.items) * len(study.conditions)
    widths = [p.get_width() for p in ax.patches]
    assert len(widths) == rows * 7
    # the shares of one row sum to one
    assert sum(widths[k * rows] for k in range(7)) == pytest.approx(1.0)
    plt.close("all")


def test_significance_mark():
    assert plot_study.significance_mark(0.2) == ""
    assert plot_study.significance_mark(0.04) == "*"
    assert plot_study.significance_mark(0.009) == "**"
    assert plot_study.significance_mark(0.0009) == "***"
    assert plot_study.significance_mark(float("nan")) == ""


@pytest.mark.slow
def test_mixed_anova_with_a_between_factor_from_participants(study_dir, tmp_path):
    results = analyse_files(study_dir / "ratings.csv", tmp_path, repeat=study_dir / "repeat.csv",
                            participants=study_dir / "participants.csv", mixed_between="gender",
                            likert=False)
    assert set(results.mixed_anova["Source"]) == {"gender", "condition", "Interaction"}
    assert len(results.mixed_anova) == 3 * 7
    assert (results.mixed_anova["ss_type"] == 2).all()
    three = analyse_files(study_dir / "ratings.csv", tmp_path / "three",
                          repeat=study_dir / "repeat.csv",
                          participants=study_dir / "participants.csv", mixed_between="gender",
                          anova_ss_type=3, likert=False)
    assert (three.mixed_anova["ss_type"] == 3).all()


@pytest.mark.slow
def test_short_command_line_prints_the_anova_table(study_dir, tmp_path, capsys):
    from hsmm_study.study.pipeline import main

    out = tmp_path / "cli"
    assert main([str(study_dir / "ratings.csv"), "--out", str(out), "--repeat",
                 str(study_dir / "repeat.csv"), "--participants",
                 str(study_dir / "participants.csv"), "--scale", "social=fun,connection",
                 "--no-likert"]) == 0
    printed = capsys.readouterr().out
    anova = pd.read_csv(out / "anova.csv")
    assert printed.splitlines()[0].split()[:3] == ["item", "Source", "n"]
    assert all(item in printed for item in anova["item"])
    assert (out / "cronbach_alpha.csv").is_file() and not (out / "likert.png").exists()
    assert main([str(study_dir / "ratings.csv"), "--out", str(out), "--scale", "social"]) == 2
    assert "--scale expects NAME=ITEM" in capsys.readouterr().err


@pytest.mark.slow
def test_short_command_line_finds_companion_files_beside_the_ratings(study_dir, complete_dir,
                                                                     tmp_path):
    from hsmm_study.study.pipeline import main

    out = tmp_path / "auto"
    assert main([str(study_dir / "ratings.csv"), "--out", str(out), "--no-likert"]) == 0
    assert (out / "would_repeat.csv").is_file() and (out / "demographics.csv").is_file()
    none = tmp_path / "none"
    assert main([str(complete_dir / "ratings.csv"), "--out", str(none), "--repeat", "none",
                 "--participants", "none", "--no-likert"]) == 0
    assert (none / "anova.csv").is_file() and not (none / "would_repeat.csv").exists()


@pytest.mark.parametrize(("argv0", "prog"), [
    ("/somewhere/bin/hsmm-study", "usage: hsmm-study study"),
    ("/somewhere/hsmm_study/study/pipeline.py", "usage: python -m hsmm_study.study.pipeline"),
])
def test_short_command_line_usage_names_the_command_typed(monkeypatch, capsys, argv0, prog):
    from hsmm_study.cli import main

    monkeypatch.setattr("sys.argv", [argv0])
    with pytest.raises(SystemExit) as exit_info:
        main(["study"])  # RATINGS and --out missing
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.startswith(prog)
