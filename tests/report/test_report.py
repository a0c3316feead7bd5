"""The report built from a small real run: every section's files exist, numbers match."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hsmm_study.experiments import registry
from hsmm_study.report import context
from hsmm_study.report.build import REPORT_HTML, REPORT_MD, artefact_main, build_report, sections
from hsmm_study.report.document import MISSING_CELL, format_number
from hsmm_study.report.runs import find_runs
from hsmm_study.report.sections import artefacts
from hsmm_study.reproduction import REPO_ROOT, plan
from hsmm_study.results import RESULTS_FILE, atomic_write_csv
from tests.report.markdown import parse_markdown_tables
from tests.runs import compose_configs

SECTION_TITLES = ("Key results", "Limitations", "Method and data", "Hyperparameters",
                  "Regularisation", "Trained models",
                  "Model comparison", "Classifier accuracy", "HSMM vs HMM on noise",
                  "Simulated Pepper trials", "User study", "Reproducibility")
#: Files each section must have produced from the tiny run (relative to the report).
EXPECTED_FILES = {
    "Method and data": ["tables/data_sources.csv"],
    "Hyperparameters": ["tables/hyperparameters.csv"],
    "Regularisation": ["tables/regularisation.csv", "figures/regularisation_metrics.png",
                       "figures/regularisation_predictions.png"],
    "Trained models": ["tables/model_handshake.csv", "tables/model_rocket_fist_bump.csv",
                       "figures/model_handshake.png", "figures/model_rocket_fist_bump.png"],
    "Model comparison": ["tables/model_comparison_mse_position.csv",
                         "figures/model_comparison.png",
                         "tables/model_comparison_regularisation.csv"],
    "Classifier accuracy": ["tables/classifier_accuracy.csv", "figures/classifier_accuracy.png",
                            "tables/classifier_accuracy_ci.csv", "tables/classifier_confusion.csv",
                            "figures/classifier_confusion.png",
                            "figures/classifier_accuracy_per_interaction.png",
                            "tables/classifier_accuracy_regularisation.csv"],
    "HSMM vs HMM on noise": ["tables/noise_test.csv", "tables/noise_test_regularisation.csv",
                             "figures/noise_test.png",
                             "figures/noise_test_example.png"],
    "Simulated Pepper trials": ["tables/pepper_trials.csv", "tables/pepper_placement_tests.csv",
                                "tables/pepper_placement_tests_replay.csv",
                                "tables/pepper_placement_wins.csv",
                                "tables/retarget_clipping.csv",
                                "tables/pepper_reach_feasibility.csv",
                                "figures/pepper_placement_reach_feasibility.png",
                                "figures/pepper_placement_distance_mean.png",
                                "figures/pepper_hand_distance.png"],
    "User study": ["tables/study_descriptives.csv", "tables/study_anova.csv",
                   "tables/study_pairwise.csv", "tables/study_would_repeat.csv",
                   "tables/study_demographics.csv", "figures/study_item_means.png",
                   "figures/study_would_repeat.png"],
    "Reproducibility": ["tables/runs.csv", "tables/versions.csv"],
}


def _check_section_files(markdown: str, out: Path, files_by_section: dict) -> None:
    """Each file exists, is not empty, is shown in its section and has its PDF/Markdown twin."""
    for title, files in files_by_section.items():
        text = _section(markdown, title)
        for rel in files:
            path = out / rel
            assert path.is_file() and path.stat().st_size > 0, rel
            assert rel in text, f"{rel} not shown in section {title!r}"
            twin = path.with_suffix(".pdf" if rel.endswith(".png") else ".md")
            assert twin.is_file() and twin.stat().st_size > 0, twin


def _section(markdown: str, title: str) -> str:
    start = markdown.index(f"\n## {title}\n")
    rest = markdown[start + len(title) + 5:]
    end = rest.find("\n## ")
    return rest if end < 0 else rest[:end]


@pytest.mark.slow
def test_every_step_ran(built):
    _, _, record = built
    statuses = {s["name"]: s["status"] for s in record["steps"]}
    assert "failed" not in statuses.values(), statuses
    assert statuses["model_comparison"] == "ok" and statuses["study_analysis"] == "ok"


def _declared(entry) -> list[re.Pattern]:
    """The file names ``entry`` declares, ``{...}`` parts matching any name part."""
    names = [*entry.tables, *entry.figures,
             *(str(Path(f).with_suffix(".pdf")) for f in entry.figures)]
    return [re.compile(re.sub(r"\\\{\w+\\\}", r"[A-Za-z0-9_]+", re.escape(n)) + "$")
            for n in names]


@pytest.mark.slow
def test_every_file_a_run_writes_is_declared_by_its_experiment(built):
    results, _, _ = built
    for folder in sorted(p.parent for p in results.glob("*/manifest.json")):
        name = json.loads((folder / "manifest.json").read_text())["config"]["experiment"]["name"]
        patterns = _declared(registry.experiment(name))
        written = [p.name for p in folder.iterdir()
                   if p.is_file() and p.name not in (RESULTS_FILE, "manifest.json")]
        undeclared = [f for f in written if not any(pt.match(f) for pt in patterns)]
        assert not undeclared, (folder.name, undeclared)


@pytest.mark.slow
def test_every_section_has_its_files(built):
    _, out, _ = built
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    for title in SECTION_TITLES:
        assert f"\n## {title}\n" in markdown, title
    _check_section_files(markdown, out, EXPECTED_FILES)


def _cells_equal(shown: str, value) -> bool:
    if isinstance(value, float) and math.isnan(value):
        return shown == MISSING_CELL
    if isinstance(value, (bool, np.bool_)):
        return shown == format_number(bool(value))
    if isinstance(value, (int, float, np.integer, np.floating)):
        if shown in ("inf", "-inf"):
            return float(shown) == float(value)
        return math.isclose(float(shown), float(value), rel_tol=5e-4, abs_tol=1e-12)
    return shown == str(value)


@pytest.mark.slow
def test_markdown_numbers_equal_the_csv_tables(built):
    _, out, _ = built
    tables = parse_markdown_tables((out / REPORT_MD).read_text(encoding="utf-8"))
    linked = [(link, cells) for link, cells in tables if link is not None]
    assert len(linked) >= 15
    for link, cells in linked:
        csv = pd.read_csv(out / link, keep_default_na=True)
        # the caption's constant columns come back (after the shown ones) in the parse
        assert sorted(cells.columns) == sorted(csv.columns), link
        assert len(cells) == len(csv), link
        cells = cells[list(csv.columns)]
        for column in csv.columns:
            for shown, value in zip(cells[column], csv[column], strict=True):
                assert _cells_equal(shown, value), (link, column, shown, value)


def _md_table(out: Path, csv_name: str) -> pd.DataFrame:
    tables = parse_markdown_tables((out / REPORT_MD).read_text(encoding="utf-8"))
    matches = [cells for link, cells in tables if link == f"tables/{csv_name}.csv"]
    assert len(matches) == 1, csv_name
    return matches[0]


@pytest.mark.slow
def test_accuracy_in_markdown_equals_the_runs_results(built):
    results, out, _ = built
    raw = pd.read_csv(results / "classifier_accuracy" / RESULTS_FILE)
    acc = raw[(raw["metric"] == "accuracy") & (raw["interaction"] == "overall")]
    expected = acc.groupby(["classifier", "fraction"])["value"].mean() * 100
    shown = _md_table(out, "classifier_accuracy")
    assert len(shown) == len(expected)
    for row in shown.itertuples(index=False):
        key = (row.classifier, round(float(row.observed_percent) / 100, 6))
        value = expected[(key[0], min(expected.loc[key[0]].index, key=lambda f: abs(f - key[1])))]
        assert float(row.overall) == pytest.approx(value, rel=5e-4, abs=1e-9)
    # the reference's percentages sit beside the majority-vote rows only
    majority = shown[shown["classifier"] == "majority_vote"]
    assert majority["paper_overall"].astype(float).tolist()[:2] == [49.3, 71.1]
    assert set(shown.loc[shown["classifier"] != "majority_vote", "paper_overall"]) == {
        MISSING_CELL}


@pytest.mark.slow
def test_model_comparison_means_equal_the_runs_results(built):
    results, out, _ = built
    raw = pd.read_csv(results / "model_comparison" / RESULTS_FILE)
    raw = raw[raw["metric"] == "mse_position"]
    means = raw.groupby(["interaction", "approach"])["value"].mean()
    shown = _md_table(out, "model_comparison_mse_position")
    per = shown[shown["interaction"] != "average"]
    assert len(per) == len(means)
    for row in per.itertuples(index=False):
        assert float(row.mean) == pytest.approx(means[(row.interaction, row.approach)], rel=5e-4)
    average = shown[shown["interaction"] == "average"].set_index("approach")["mean"].astype(float)
    expected = raw.groupby(["approach", "repeat"])["value"].mean().groupby("approach").mean()
    for approach, value in expected.items():
        assert average[approach] == pytest.approx(value, rel=5e-4)


@pytest.mark.slow
def test_would_repeat_counts_equal_the_study_csvs(built):
    _, out, _ = built
    folder = REPO_ROOT / "examples" / "study" / "simulated"
    answers = pd.read_csv(folder / "repeat.csv")
    people = pd.read_csv(folder / "participants.csv")
    included = set(people.loc[people["included"] == "yes", "participant"])
    answers = answers[answers["participant"].isin(included)]
    shown = _md_table(out, "study_would_repeat").set_index("condition")
    for condition, block in answers.groupby("condition"):
        assert int(shown.at[condition, "n_yes"]) == int((block["would_repeat"] == "yes").sum())
        assert int(shown.at[condition, "n"]) == len(block)
    assert "SIMULATED example study" in _section(
        (out / REPORT_MD).read_text(encoding="utf-8"), "User study")


@pytest.mark.slow
def test_key_results_state_every_average_comparison_as_its_table(built):
    """One sentence per approach's average over interactions, with the table's mean and p and
    the direction the table's `better` column gives; no key result is missing."""
    results, out, _ = built
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    key = _section(markdown, "Key results")
    assert "**Missing:**" not in key
    key = key[key.index("Model comparison ("):key.index("HSMM vs HMM on noise (")]
    stats = pd.read_csv(out / "tables" / "model_comparison_mse_position.csv")
    average = stats[(stats["interaction"] == "average") & (stats["approach"] != "hsmm")]
    assert not average.empty
    for _, row in average.iterrows():
        sentences = [line for line in key.splitlines()
                     if line.startswith("- On the average") and f"`{row['approach']}`" in line]
        assert len(sentences) == 1, row["approach"]
        sentence = sentences[0]
        assert format_number(row["mean"]) in sentence
        if row["significant"]:
            assert f"`{row['better']}` has the lower" in sentence
        else:
            assert "do not differ significantly" in sentence


#: Figures the report no longer shows because another figure has the same panel.
DUPLICATE_FIGURES = ("transitions_handshake.png", "transitions_rocket_fist_bump.png",
                     "sim_hand_distance.png")


@pytest.mark.slow
@pytest.mark.parametrize("column_px", [992, 768])  # the text column at 1280 and 800 px
def test_every_figure_reads_at_its_shown_size_in_one_palette(built, column_px):
    """Every figure of the report: its smallest text >= 9 pt where the report shows it,
    legends outside the data, every palette name in its legend in the palette's colour,
    figures of simulated data labelled SIMULATED, no panel shown twice."""
    from hsmm_study.plotting import style

    _, out, _ = built
    pngs = sorted((out / "figures").glob("*.png"))
    assert len(pngs) >= 15
    colours: dict[str, set[str]] = {}
    for png in pngs:
        facts = style.png_figure_facts(png)
        shown = facts.shown_points(column_px)
        assert shown >= style.MIN_FONT_PT - 1e-6, (png.name, shown, facts.min_font_text)
        assert facts.legends_over_data == (), png.name
        for label, colour in facts.legend_colours.items():
            name = label.split(" (")[0]  # "majority_vote (this package)"
            if name in style.COLOURS:
                colours.setdefault(name, set()).add(colour)
        simulated = png.stem.startswith(("pepper_", "sim_", "study_"))  # the example study
        assert facts.simulated == simulated, png.name
    assert {name: seen for name, seen in colours.items()} == \
        {name: {style.colour(name)} for name in colours}
    assert {"hsmm", "hmm", "hard_coded", "hsmm_ik"} <= set(colours)
    assert not [name for name in DUPLICATE_FIGURES if (out / "figures" / name).exists()]
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    assert "* p < 0.05" not in markdown  # significance is said with its direction


@pytest.mark.slow
def test_html_is_self_contained(built):
    _, out, _ = built
    html = (out / REPORT_HTML).read_text(encoding="utf-8")
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    n_figures = markdown.count("](figures/") - markdown.count("([PDF](figures/")
    assert n_figures >= 15
    assert html.count('src="data:image/png;base64,') == n_figures
    assert 'src="figures/' not in html
    assert html.count("<table ") == len(parse_markdown_tables(markdown))


@pytest.mark.slow
def test_manifest_lists_every_run_and_file(built):
    results, out, _ = built
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    runs = find_runs(results)
    folders = {e["folder"] for e in manifest["runs"]}
    assert folders == {context.folder_label(r.folder, results) for rs in runs.values()
                       for r in rs}
    for entry in manifest["runs"]:
        assert entry["command"].startswith("hsmm-study experiment=")
        assert entry["config"]["seed"] == entry["seed"]
        assert entry["versions"]["numpy"] == np.__version__
    for rel in manifest["files"]:
        assert (out / rel).is_file(), rel
    assert "reproduce" in manifest["commands"] and "report" in manifest["commands"]


@pytest.mark.slow
def test_partial_results_rebuild_removes_stale_files(built, tmp_path):
    results, out, _ = built
    partial = tmp_path / "results"
    shutil.copytree(results / "study_analysis", partial / "study_analysis")
    # an interrupted job: results without a manifest must not count as a run
    atomic_write_csv(pd.DataFrame({"x": [1]}), partial / "broken" / RESULTS_FILE)
    report = tmp_path / "reports"
    shutil.copytree(out, report)
    build_report(partial, report)
    markdown = (report / REPORT_MD).read_text(encoding="utf-8")
    assert "no complete `model_comparison` run" in markdown
    assert "hsmm-study experiment=report/model_comparison" in markdown
    manifest = json.loads((report / "manifest.json").read_text(encoding="utf-8"))
    on_disk = {p.relative_to(report).as_posix() for sub in ("figures", "tables")
               for p in (report / sub).iterdir()}
    assert on_disk == {f for f in manifest["files"] if f.startswith(("figures/", "tables/"))}
    assert not (report / "figures" / "model_comparison.png").exists()
    assert [e["experiment"] for e in manifest["runs"]] == ["study_analysis"]


@pytest.mark.slow
def test_analysis_script_writes_the_same_table(built, tmp_path):
    results, out, _ = built
    assert artefact_main("classifier_accuracy", [str(results), "--out", str(tmp_path)]) == 0
    assert ((tmp_path / "tables" / "classifier_accuracy.csv").read_text()
            == (out / "tables" / "classifier_accuracy.csv").read_text())
    scripts = {p.stem for p in (REPO_ROOT / "analysis").glob("*.py")}
    assert scripts == set(artefacts())


@pytest.mark.slow
def test_sections_cover_every_artefact(built, tmp_path):
    results, _, _ = built
    ctx = context.Context(runs=find_runs(results), out_dir=tmp_path, results_dir=results)
    titles = [title for title, _ in sections(ctx)]
    assert titles == list(SECTION_TITLES[:-1])


@pytest.mark.slow
def test_regularisation_ablation_tables_match_their_runs(built):
    """The default column is the main table's number; each setting comes from its own run."""
    results, out, _ = built
    ablation = pd.read_csv(out / "tables" / "classifier_accuracy_regularisation.csv")
    main = pd.read_csv(out / "tables" / "classifier_accuracy.csv")
    default = context.reg_label(context.DEFAULT_REG_SETTING)
    assert list(ablation.columns[2:5]) == [default, "absolute reg",
                                           "absolute reg, reg² per M-step (reference "
                                           "implementation)"]
    merged = ablation.merge(main, on=["classifier", "observed_percent"])
    np.testing.assert_allclose(merged[default], merged["overall"], rtol=1e-12)
    reference_run = pd.read_csv(results / "classifier_accuracy_reference_reg" / RESULTS_FILE)
    acc = reference_run[(reference_run["metric"] == "accuracy")
                        & (reference_run["interaction"] == "overall")]
    expected = acc.groupby(["classifier", "fraction"])["value"].mean() * 100
    got = ablation.set_index(["classifier", "observed_percent"])[
        "absolute reg, reg² per M-step (reference implementation)"]
    np.testing.assert_allclose(got.sort_index().to_numpy(), expected.sort_index().to_numpy(),
                               rtol=1e-12)
    noise = pd.read_csv(out / "tables" / "noise_test_regularisation.csv")
    main_noise = pd.read_csv(out / "tables" / "noise_test.csv")
    average = main_noise[main_noise["interaction"] == "average"].set_index("approach")["mean"]
    assert list(noise["regularisation"]) == list(ablation.columns[2:5])
    np.testing.assert_allclose(noise.loc[0, ["hsmm_mean", "hmm_mean"]].to_numpy(dtype=float),
                               [average["hsmm"], average["hmm"]], rtol=1e-12)
    comparison = pd.read_csv(out / "tables" / "model_comparison_regularisation.csv")
    assert comparison["interaction"].iloc[-1] == "average"
    assert comparison[default].notna().all() and comparison["absolute reg"].notna().all()


@pytest.mark.slow
def test_report_of_one_run_shows_it_and_names_every_missing_run(built_small):
    """A report of one run names every missing run with the command of its plan step."""
    results, out = built_small
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    for title in SECTION_TITLES:
        assert f"\n## {title}\n" in markdown, title
    shown = {"Trained models": ["tables/model_handshake.csv", "figures/model_handshake.png"],
             "Reproducibility": EXPECTED_FILES["Reproducibility"]}
    _check_section_files(markdown, out, shown)
    assert not (out / "tables" / "model_rocket_fist_bump.csv").exists()
    for experiment in ("hyperparameters", "regularisation", "model_comparison",
                       "classifier_accuracy", "noise_test", "pepper_trials", "study_analysis"):
        assert f"no complete `{experiment}` run" in markdown, experiment
        assert f"hsmm-study experiment=report/{experiment}" in markdown, experiment
    runs = find_runs(results)
    assert set(runs) == {"model_inspection"}
    ctx = context.Context(runs=runs, out_dir=out / "ctx", results_dir=results)
    assert [title for title, _ in sections(ctx)] == list(SECTION_TITLES[:-1])


@pytest.mark.slow
def test_full_plan_uses_real_data_for_the_model_experiments():
    """The report's settings come from conf/experiment/report/*.yaml (composed here)."""
    steps = plan("full")
    configs = compose_configs([s.overrides for s in steps])
    full = {s.name: cfg for s, cfg in zip(steps, configs, strict=True)}
    for step, cfg in zip(steps, configs, strict=True):
        name = step.name
        assert cfg.experiment.name == step.experiment, name
        expected = "synthetic" if name == "study_analysis" else "nuisi"
        assert cfg.dataset.name == expected, name
        if registry.experiment(cfg.experiment.name).repeated:
            assert (cfg.repeats, cfg.experiment.batch_size) == (100, 6), name
    assert full["classifier_accuracy"].features.n_steps == 250
    assert full["model_comparison"].features.n_steps is None
    assert full["noise_test_reference_reg"].model.reg_schedule == "init_then_squared"
    assert list(full["model_comparison_absolute_reg"].experiment.approaches) == ["hsmm"]
    quick = {s.name: s.overrides for s in plan("quick", repeats=2)}
    assert all("dataset=synthetic" in o and "n_jobs=1" in o for o in quick.values())
    assert quick["model_comparison"][-1] == "repeats=2"
    assert "repeats=2" not in quick["hyperparameters"]


def test_reproduce_results_relative_to_the_working_directory(tmp_path, monkeypatch):
    """Issue 12: ``reproduce --results RELATIVE`` resolved against the package checkout."""
    from hsmm_study import cli, reproduction
    from hsmm_study.report import build

    seen = {}

    def fake(results_dir, profile, **kwargs):
        seen["results"] = Path(results_dir)
        return {"steps": []}

    monkeypatch.setattr(reproduction, "run_plan", fake)
    monkeypatch.setattr(build, "build_report", lambda results, out: seen.update(built=results))
    monkeypatch.chdir(tmp_path)
    assert cli.reproduce_main(["--results", "mine", "--profile", "quick"]) == 0
    assert seen["results"] == tmp_path / "mine"
    assert cli.reproduce_main(["--profile", "quick"]) == 0
    assert seen["results"] == reproduction.DEFAULT_RESULTS_DIR
    assert seen["built"] == reproduction.REPO_ROOT / reproduction.DEFAULT_RESULTS_DIR


def test_step_commands_inside_the_checkout_record_no_machine_path():
    step = plan("full")[0]
    command = step.command(REPO_ROOT / "outputs" / "reproduce")
    assert command.endswith(f"hydra.run.dir=outputs/reproduce/{step.name}")
    assert str(REPO_ROOT) not in command
