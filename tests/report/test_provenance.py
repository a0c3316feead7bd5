"""What the report prints about how to rebuild it and what pins its runs (issue 20, items 7
and 8): commands that work from the repository root, the dirty-tree flag, input files'
size and SHA-256, wall times, and the report's own checkout state."""

from __future__ import annotations

import hashlib
import json
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from hsmm_study.report.build import MANIFEST, REPORT_MD, build_report, main
from hsmm_study.report.context import ReportCommands
from hsmm_study.report.provenance import checkout_state, run_dirty
from hsmm_study.report.runs import shown_path
from hsmm_study.reproduction import PLAN_FILE, REPO_ROOT
from hsmm_study.results import MANIFEST_FILE, write_manifest, write_results
from tests.report.markdown import parse_markdown_tables


def test_paths_are_shown_as_typed_from_the_base_folder(tmp_path):
    base = tmp_path / "repo"
    assert shown_path(base / "outputs" / "reproduce", base) == "outputs/reproduce"
    assert shown_path(tmp_path / "repro_quick", base) == "../repro_quick"
    assert shown_path(base, base) == "."
    # nothing in common but the root: absolute, not a chain of '..'
    assert shown_path(Path("/proc/sys/kernel"), base) == "/proc/sys/kernel"


def test_rebuild_commands_repeat_the_reproduction_that_filled_the_folder(tmp_path):
    results = tmp_path / "repro_quick"
    results.mkdir()
    (results / PLAN_FILE).write_text(json.dumps({
        "profile": "quick", "repeats": 2, "extra_overrides": ["model.n_iter=5"],
        "steps": []}), encoding="utf-8")
    commands = ReportCommands.of(results, tmp_path / "report_quick")
    results_shown = shown_path(results, REPO_ROOT)
    out_shown = shown_path(tmp_path / "report_quick", REPO_ROOT)
    assert commands.report == f"hsmm-study report {results_shown} --out {out_shown}"
    assert commands.reproduce == (f"hsmm-study reproduce --fresh --profile quick --repeats 2 "
                                  f"--results {results_shown} --out {out_shown} model.n_iter=5")
    assert commands.make("reproduce") is None  # make has no profile or repeats
    assert commands.make("report") == f"make report RESULTS={results_shown} OUT={out_shown}"
    steps = commands.steps("noise_test")
    assert steps and all(f"hydra.run.dir={results_shown}/" in s for s in steps)
    assert all("dataset=synthetic" in s and s.endswith(
        f"model.n_iter=5 hydra.run.dir={results_shown}/{s.rsplit('/', 1)[1]}") for s in steps)
    default = ReportCommands.of(REPO_ROOT / "outputs" / "reproduce", REPO_ROOT / "reports")
    assert default.make("report") == "make report"
    assert default.make("reproduce") == "make reproduce"
    assert default.report == "hsmm-study report outputs/reproduce --out reports"


def _fake_runs(root: Path) -> tuple[Path, Path, dict]:
    """Two complete noise_test runs that read one input file; the second one dirty."""
    data = root / "inputs" / "ratings.csv"
    data.parent.mkdir(parents=True)
    data.write_text("participant,score\np1,3\np2,5\n", encoding="utf-8")
    rows = pd.DataFrame({"run_id": ["r"], "seed": [0], "dataset": ["synthetic"],
                         "interaction": ["handshake"], "approach": ["hsmm"],
                         "metric": ["mse_position"], "value": [0.1]})
    walls = {"noise_clean": 1.5, "noise_dirty": 62.25}
    for name, wall in walls.items():
        folder = root / "runs" / name
        write_results(rows, folder)
        write_manifest(folder, {"seed": 0, "experiment": {"name": "noise_test"}}, seed=0,
                       wall_time=wall, inputs=[data], overrides=["experiment=noise_test"])
        manifest = json.loads((folder / MANIFEST_FILE).read_text(encoding="utf-8"))
        manifest["git_dirty"] = name == "noise_dirty"
        (folder / MANIFEST_FILE).write_text(json.dumps(manifest), encoding="utf-8")
    return root / "runs", data, walls


def test_the_report_pins_its_runs_and_flags_uncommitted_changes(tmp_path):
    results, data, walls = _fake_runs(tmp_path)
    out = tmp_path / "report"
    build_report(results, out)
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    warning = ("> **Uncommitted changes:** 1 of 2 runs (`noise_dirty`) were made from a "
               "checkout with uncommitted changes")
    assert markdown.count(warning) == 2  # under the title and in the reproducibility part
    assert markdown.index(warning) < markdown.index("\n## ")
    tables = dict(parse_markdown_tables(markdown))
    inputs = tables["tables/inputs.csv"]
    assert inputs["file"].tolist() == [shown_path(data, REPO_ROOT)]
    assert inputs["sha256"].tolist() == [hashlib.sha256(data.read_bytes()).hexdigest()]
    assert inputs["size_bytes"].tolist() == [str(len(data.read_bytes()))]
    assert inputs["runs"].tolist() == ["2"]
    runs = tables["tables/runs.csv"].set_index("folder")
    assert runs.loc["noise_dirty", "uncommitted_changes"] == "yes"
    assert runs.loc["noise_clean", "uncommitted_changes"] == "no"
    assert "Wall time of the 2 run(s): 63.75 s (0 h 1 min) in total, 62.25 s the longest." \
        in markdown
    environment = tables["tables/versions.csv"].set_index("component")
    assert {"python", "platform", "numpy"} <= set(environment.index)
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert manifest["total_wall_time_s"] == pytest.approx(sum(walls.values()))
    entries = {e["folder"]: e for e in manifest["runs"]}
    assert entries["noise_dirty"]["git_dirty"] and not entries["noise_clean"]["git_dirty"]
    assert entries["noise_clean"]["inputs"][0]["sha256"] == inputs["sha256"][0]


def test_older_manifests_are_dirty_by_their_note():
    assert run_dirty({"git_note": "uncommitted changes present"})
    assert not run_dirty({"git_note": "clean checkout"})
    assert not run_dirty({"git_note": "uncommitted changes present", "git_dirty": False})
    assert not run_dirty({})


def test_every_printed_command_works_from_the_repository_root(tmp_path, monkeypatch):
    """Built from another folder with relative paths, the report's commands still name its
    folders correctly when run from the repository root (issue 20, item 7)."""
    _fake_runs(tmp_path)
    monkeypatch.chdir(tmp_path)
    build_report(Path("runs"), Path("report"))
    markdown = (tmp_path / "report" / REPORT_MD).read_text(encoding="utf-8")
    [generated] = re.findall(r"Generated by `([^`]+)`", markdown)
    rebuilds = set(re.findall(r"then rebuild the report with `([^`]+)`", markdown))
    assert rebuilds == {generated}
    for step in re.findall(r"Produce it with (.+?), then rebuild", markdown):
        for command in re.findall(r"`([^`]+)`", step):
            folder = Path(command.rsplit("hydra.run.dir=", 1)[1])
            target = (REPO_ROOT / folder).resolve()
            assert target.parent == (tmp_path / "runs").resolve(), command
    for line in markdown.split("run from the repository root:\n\n```\n", 1)[1].split(
            "```", 1)[0].splitlines():
        folder = Path(line.rsplit("hydra.run.dir=", 1)[1])
        assert (REPO_ROOT / folder).resolve().parent == (tmp_path / "runs").resolve(), line
    shutil.rmtree(tmp_path / "report")
    monkeypatch.chdir(REPO_ROOT)
    args = shlex.split(generated)
    assert args[:2] == ["hsmm-study", "report"]
    assert main(args[2:]) == 0
    assert (tmp_path / "report" / REPORT_MD).read_text(encoding="utf-8") == markdown


def _git(root: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@example.org", *args],
                   cwd=root, check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_the_reports_own_folder_does_not_make_the_checkout_dirty(tmp_path):
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports" / "report.md").write_text("old\n", encoding="utf-8")
    (tmp_path / "code.py").write_text("x = 1\n", encoding="utf-8")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-qm", "start")
    (tmp_path / "reports" / "report.md").write_text("rebuilt\n", encoding="utf-8")
    state = checkout_state(tmp_path, exclude=tmp_path / "reports")
    assert state["dirty"] is False and state["note"] == "clean checkout"
    assert checkout_state(tmp_path)["dirty"] is True
    (tmp_path / "code.py").write_text("x = 2\n", encoding="utf-8")
    state = checkout_state(tmp_path, exclude=tmp_path / "reports")
    assert state["dirty"] is True and state["note"] == "uncommitted changes present"
    assert checkout_state(tmp_path / "reports", exclude=tmp_path / "reports")["dirty"] is True


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_make_report_without_runs_says_what_to_run_first(tmp_path):
    missing = tmp_path / "no_runs"
    done = subprocess.run(["make", "-s", "report", f"RESULTS={missing}"], cwd=REPO_ROOT,
                          capture_output=True, text=True, check=False)
    assert done.returncode != 0
    assert f"{missing} holds no runs yet" in done.stdout
    assert "make reproduce" in done.stdout and "hsmm-study reproduce --profile quick" in (
        done.stdout)
    assert not missing.exists()
