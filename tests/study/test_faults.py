"""Issue 22, the user study: a long list of problems is one ``error:`` line naming the file
that holds all of them; a study of one participant says so; ``hsmm-study study`` keeps its
INFO logging in its log file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hsmm_study import cli
from hsmm_study.results import PROBLEMS_FILE, ProblemList, is_complete
from hsmm_study.study import statistics as stats
from hsmm_study.study.pipeline import LOG_FILE
from hsmm_study.study.validation import validate_study
from tests.cli_runs import run_cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "study" / "simulated"


def _ratings(tmp_path: Path, edit=None) -> Path:
    ratings = pd.read_csv(EXAMPLE / "ratings.csv", dtype=str)
    if edit is not None:
        ratings = edit(ratings)
    path = tmp_path / "in" / "ratings.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    ratings.to_csv(path, index=False)
    return path


def _trial_zero(ratings: pd.DataFrame) -> pd.DataFrame:
    return ratings.assign(trial="0")  # the reproducer: every trial 0


def test_many_problems_are_one_line_naming_the_file_with_all_of_them(tmp_path, capsys):
    ratings, out = _ratings(tmp_path, _trial_zero), tmp_path / "out"
    assert cli.main(["study", str(ratings), "--out", str(out), "--repeat", "none",
                     "--participants", "none"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    listed = (out / PROBLEMS_FILE).read_text().splitlines()
    n_rows = len(pd.read_csv(ratings))
    assert len(listed) >= n_rows  # one problem per rating row at least
    assert line == (f"error: {len(listed)} problem(s) in the study files; the first: "
                    f"{listed[0]}; all {len(listed)} in {out / PROBLEMS_FILE}")
    assert listed[0] == f"{ratings} line 2: trial '0' is not a positive integer"


def test_a_study_runs_problems_go_into_its_run_folder(tmp_path, monkeypatch, capsys):
    ratings, folder = _ratings(tmp_path, _trial_zero), tmp_path / "run"
    code, err = run_cli(monkeypatch, capsys, "experiment=study_analysis",
                        f"study.ratings={ratings}", "study.repeat=null",
                        "study.participants=null", f"hydra.run.dir={folder}")
    assert code == 2 and len(err) == 2 and err[1].startswith("hint: ")
    listed = (folder / PROBLEMS_FILE).read_text().splitlines()
    assert err[0].endswith(f"; all {len(listed)} in {folder / PROBLEMS_FILE}")
    assert not is_complete(folder)


def test_a_problem_list_pickles_for_a_launchers_worker():
    import pickle

    problems = ProblemList("2 problem(s) in the study files", ["a line 2: x", "a line 3: y"])
    back = pickle.loads(pickle.dumps(problems))
    assert back.problems == problems.problems and str(back) == str(problems)


def test_the_study_command_logs_info_to_its_file_not_stderr(tmp_path, capsys, monkeypatch):
    import logging

    monkeypatch.setattr(logging.getLogger(), "handlers", [])  # as in a fresh process
    out = tmp_path / "out"
    args = ["study", str(EXAMPLE / "ratings.csv"), "--out", str(out), "--no-likert"]
    try:
        assert cli.main(args) == 0
        assert capsys.readouterr().err == ""
        assert "repeat=auto: using" in (out / LOG_FILE).read_text()
        # --verbose logs on stderr too: shown by a run that stops at a bad --scale, after
        # the companion files are looked up (a second whole analysis would check no more)
        assert cli.main([*args, "--verbose", "--scale", "no_items"]) == 2
        err = capsys.readouterr().err
        assert "repeat=auto: using" in err and "error: --scale expects NAME=ITEM" in err
    finally:
        for handler in logging.getLogger().handlers:
            handler.close()


def _one_participant(ratings: pd.DataFrame) -> pd.DataFrame:
    return ratings[ratings["participant"] == ratings["participant"].iloc[0]]


def test_a_study_of_one_participant_needs_at_least_two(tmp_path, capsys):
    ratings = pd.read_csv(EXAMPLE / "ratings.csv", dtype=str)
    with pytest.raises(ProblemList) as caught:
        validate_study(_one_participant(ratings))
    assert caught.value.problems == [
        f"ratings.csv: needs at least 2 participants, found 1 ({ratings['participant'][0]})"]
    path, out = _ratings(tmp_path, _one_participant), tmp_path / "out"
    assert cli.main(["study", str(path), "--out", str(out), "--repeat", "none",
                     "--participants", "none"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == (f"error: 1 problem(s) in the study files: {path}: needs at least 2 "
                    f"participants, found 1 ({ratings['participant'][0]})")


def test_a_test_of_one_participant_says_so_not_zero_variance():
    means = pd.DataFrame({"participant": ["P01", "P01"], "condition": ["a", "b"],
                          "item": ["x", "x"], "rating": [3.0, 5.0]})
    anova = stats.rm_anova(means, ["a", "b"])
    assert set(anova["note"]) == {"undefined: needs at least 2 participants, found 1"}
    pairs = stats.pairwise_ttests(means, ["a", "b"])
    assert set(pairs["note"]) == {"undefined: needs at least 2 participants, found 1"}
    assert stats.degenerate_pair(np.array([3.0]), np.array([5.0])) == (
        "undefined: needs at least 2 participants, found 1")
