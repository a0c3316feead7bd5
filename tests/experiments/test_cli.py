"""The console script: single runs, joblib and submitit multiruns, resume, collect."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from hydra.errors import ConfigCompositionException

from hsmm_study.experiments.jobs import run_job
from hsmm_study.results import MANIFEST_FILE, RESULTS_FILE, collect, is_complete
from tests.cli_runs import run_cli
from tests.experiments.conftest import compose_config

REPO = Path(__file__).resolve().parents[2]
#: The cheapest job: one small fit per run.
CHEAP = ["experiment=model_inspection", "dataset.n_demos_per_interaction=3", "model.n_iter=3"]


def hsmm_study(*args, cwd, full_error=True):
    """Run ``python -m hsmm_study.cli ARGS`` in ``cwd`` (not the repo: any folder works)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    if full_error:
        env["HYDRA_FULL_ERROR"] = "1"
    return subprocess.run([sys.executable, "-m", "hsmm_study.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def _jobs(sweep_dir: Path) -> list[Path]:
    return sorted(p.parent for p in sweep_dir.glob("*/.hydra"))


@pytest.mark.slow
def test_single_run_writes_results_manifest_and_figure_from_any_folder(tmp_path):
    run_dir = tmp_path / "run"
    out = hsmm_study(*CHEAP, f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert is_complete(run_dir)
    for name in ("model_inspection.png", "transition_matrix.csv", "durations.csv"):
        assert (run_dir / name).stat().st_size > 0
    assert f"results in {run_dir / RESULTS_FILE}" in out.stdout
    results = pd.read_csv(run_dir / RESULTS_FILE)
    ranks = results.loc[results["metric"] == "temporal_rank", "value"]
    assert sorted(ranks) == [1.0, 2.0, 3.0, 4.0]  # handshake: 4 states in temporal order
    # The same config again finds the complete results and skips the job; another
    # config in the same folder is refused and the complete results stay.
    before = (run_dir / MANIFEST_FILE).read_bytes()
    assert run_job(compose_config(CHEAP), run_dir) is None
    assert (run_dir / MANIFEST_FILE).read_bytes() == before
    with pytest.raises(ValueError, match=r"another configuration \(seed: 0 -> 5\)"):
        run_job(compose_config([*CHEAP, "seed=5"]), run_dir)
    assert (run_dir / MANIFEST_FILE).read_bytes() == before


def test_misspelt_override_fails_before_running_and_lists_valid_keys(tmp_path, monkeypatch,
                                                                      capsys):
    # in process (tests/cli_runs.py): the console script's main on the same sys.argv
    code, err = run_cli(monkeypatch, capsys, "experiment=model_inspection",
                        "experiment.interactoin=rocket", f"hydra.run.dir={tmp_path / 'run'}")
    assert code == 2
    assert err == ["error: config key experiment.interactoin is not in the config (did "
                   "you mean experiment.interaction?); valid keys under experiment: "
                   "interaction, name, plot_dims"]
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_joblib_multirun_collect_and_resume(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=local_parallel", *CHEAP, "model.reg=1e-2,1e-3",
            f"hydra.sweep.dir={sweep}"]
    out = hsmm_study(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    jobs = _jobs(sweep)
    assert len(jobs) == 2 and all(is_complete(j) for j in jobs)
    table = collect(sweep)
    assert sorted(table["model.reg"].unique()) == ["0.001", "0.01"]
    assert table.groupby("job").size().tolist() == [28, 28]  # 4 states x (3 + 4) rows each

    # Interrupt one job (its results gone), re-run the sweep (the launcher does not change
    # the job folders): only that job runs again.
    kept, lost = jobs
    kept_manifest = (kept / MANIFEST_FILE).read_bytes()
    (lost / RESULTS_FILE).unlink()
    assert not is_complete(lost)
    again = hsmm_study(*[a for a in args if not a.startswith("hydra/launcher")], cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("already complete") == 1
    assert is_complete(lost)
    assert (kept / MANIFEST_FILE).read_bytes() == kept_manifest

    merged = hsmm_study("collect", str(sweep), cwd=tmp_path)
    assert merged.returncode == 0, merged.stderr
    assert "from 2 jobs" in merged.stdout
    assert len(pd.read_csv(sweep / "collected.csv")) == 56


@pytest.mark.slow
def test_submitit_local_multirun_writes_every_job(tmp_path):
    sweep = tmp_path / "sweep"
    out = hsmm_study("-m", "hydra/launcher=local_submitit", *CHEAP, "seed=1,2",
                     f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    jobs = _jobs(sweep)
    assert len(jobs) == 2 and all(is_complete(j) for j in jobs)
    table = collect(sweep)
    assert sorted(table["override.seed"].unique()) == ["1", "2"]
    assert sorted(table["seed"].unique()) == [1, 2]  # the seed is in every row


@pytest.mark.parametrize("make", [False, True])
def test_collect_of_a_wrong_or_empty_folder_is_a_message_not_a_traceback(tmp_path, capsys, make):
    from hsmm_study.cli import main

    folder = tmp_path / "sweep"
    if make:
        (folder / "job_without_results").mkdir(parents=True)
    assert main(["collect", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert ("no complete job under" if make else "is not a folder") in err
    assert str(folder) in err and not (folder / "collected.csv").exists()


@pytest.mark.slow
def test_other_config_into_a_complete_folder_is_refused_and_nothing_is_relabelled(tmp_path):
    """Issue 12: a second run with another model.reg into the folder of a complete run made
    ``collect`` and the report label the old results with the new reg (Hydra rewrote
    ``.hydra/overrides.yaml``)."""
    from hsmm_study.report.runs import load_run

    run_dir = tmp_path / "run"
    first = hsmm_study(*CHEAP, "model.reg=0.01", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    results = (run_dir / RESULTS_FILE).read_bytes()
    second = hsmm_study(*CHEAP, "model.reg=0.001", f"hydra.run.dir={run_dir}", cwd=tmp_path,
                        full_error=False)
    assert second.returncode == 2
    assert "holds a complete run of another configuration (model.reg: 0.01 -> 0.001)" in (
        second.stderr)
    assert "Traceback" not in second.stderr
    assert (run_dir / RESULTS_FILE).read_bytes() == results and is_complete(run_dir)
    assert "model.reg=0.001" in (run_dir / ".hydra" / "overrides.yaml").read_text()
    assert set(collect(run_dir)["model.reg"]) == {"0.01"}
    (run,) = load_run(run_dir)
    assert "model.reg=0.01" in run.command() and "model.reg=0.001" not in run.command()


def _tidy_file(path):
    from hsmm_study.data.synthetic import generate_synthetic
    from hsmm_study.data.tidy import write_tidy

    write_tidy(generate_synthetic(n_demos_per_interaction=3, random_state=0), path)
    return path


@pytest.mark.slow
def test_changed_input_data_is_not_complete_and_reruns(tmp_path, caplog):
    """Issue 12: editing the tidy CSV of a finished run and rerunning said 'already
    complete (skipped)'; the manifest recorded only the path."""
    csv = _tidy_file(tmp_path / "demos.csv")
    leader = "[" + ",".join(f"leader_right_wrist_{a}" for a in "xyz") + "]"
    follower = "[" + ",".join(f"follower_right_wrist_{a}" for a in "xyz") + "]"
    ignore = "[" + ",".join(f"{r}_{j}_{a}" for r in ("leader", "follower")
                            for j in ("right_shoulder", "right_elbow") for a in "xyz") + "]"
    cfg = compose_config(["experiment=model_inspection", "model.n_iter=3", "dataset=tidy",
                          f"dataset.path={csv}", f"dataset.leader={leader}",
                          f"dataset.follower={follower}", f"dataset.ignore={ignore}",
                          "dataset.rate_hz=30"])
    run_dir = tmp_path / "run"
    assert run_job(cfg, run_dir) is not None
    manifest = json.loads((run_dir / MANIFEST_FILE).read_text())
    (entry,) = manifest["inputs"]
    assert entry["path"] == str(csv) and entry["size"] == csv.stat().st_size
    assert len(entry["sha256"]) == 64
    assert run_job(cfg, run_dir) is None  # unchanged: resumed
    lines = csv.read_text().splitlines(keepends=True)
    lines[1] = lines[1].replace(",0.", ",1.", 1)
    csv.write_text("".join(lines))
    rerun = run_job(cfg, run_dir)
    assert rerun is not None
    assert f"{csv} changed (size" in caplog.text
    assert json.loads((run_dir / MANIFEST_FILE).read_text())["inputs"][0]["sha256"] != (
        entry["sha256"])


@pytest.mark.parametrize("override, message", [
    ("model.tol=-1", "config key model.tol must be >= 0, found -1"),
    ("seed=-1", "config key seed must be >= 0, found -1"),
    ("experiment.batch_size=0", "config key experiment.batch_size must be >= 1, found 0"),
    ("n_jobs=0", "config key n_jobs must be a positive number"),
    ("model.states_per_interaction.handshake=0",
     "config key model.states_per_interaction.handshake must be >= 1, found 0"),
    ("model.reg=0", "config key model.reg must be > 0, found 0"),
])
def test_bad_config_values_name_the_key(override, message, tmp_path):
    experiment = ["experiment=noise_test" if override.startswith("experiment.")
                  else "experiment=model_inspection"]
    cfg = compose_config([*experiment, override])
    with pytest.raises(ValueError, match=re.escape(message)):
        run_job(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
@pytest.mark.parametrize("overrides, message", [
    (["model.reg_scale=metres"],
     "config key model.reg_scale must be one of ['data', 'absolute'], found 'metres'"),
    (["model.reg_schedule=pbdlib"], "config key model.reg_schedule must be one of "
     "['constant', 'init_then_squared'], found 'pbdlib'"),
    (["model.kind=hsmm,hmn"], "config key model.kind must be one of ['hsmm', 'hmm'], "
     "found 'hmn'"),
    (["experiment=classifier_accuracy", "experiment.classifiers=[majority_vote,vote]"],
     "config key experiment.classifiers[1] must be one of ['majority_vote', 'log_likelihood'], "
     "found 'vote'"),
])
def test_a_word_outside_an_enum_fails_at_composition(overrides, message, tmp_path,
                                                     monkeypatch, capsys):
    """Closed sets are Enum field types: composition rejects a wrong word, and
    ``hsmm-study`` (also for a sweep, before any job) names the key and the allowed words
    (in process: the console script's main on the same sys.argv)."""
    single = [o.replace("hsmm,", "") for o in overrides]
    with pytest.raises(ConfigCompositionException):
        compose_config(single)
    sweep = ["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}"] if single != overrides else []
    code, err = run_cli(monkeypatch, capsys, *sweep, *overrides,
                        f"hydra.run.dir={tmp_path / 'run'}")
    assert code == 2
    assert err == [f"error: {message}"]
    assert not (tmp_path / "run").exists() and not list(tmp_path.glob("sweep/*/.hydra"))


def test_a_bad_enum_value_is_one_line_on_stderr_with_exit_code_2(tmp_path, monkeypatch,
                                                                  capsys):
    code, err = run_cli(monkeypatch, capsys, "model.reg_scale=relatve",
                        f"hydra.run.dir={tmp_path / 'run'}")
    assert code == 2
    assert err == ["error: config key model.reg_scale must be one of ['data', "
                   "'absolute'], found 'relatve'"]
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_bad_input_is_one_line_on_stderr_with_exit_code_2(tmp_path):
    out = hsmm_study(*CHEAP, "model.tol=-1", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path,
                     full_error=False)
    assert out.returncode == 2
    assert out.stderr.startswith("error: config key model.tol must be >= 0, found -1")
    assert "Traceback" not in out.stderr and len(out.stderr.splitlines()) == 2
    assert out.stderr.splitlines()[1].startswith("hint: HYDRA_FULL_ERROR=1 hsmm-study")
    full = hsmm_study(*CHEAP, "model.tol=-1", f"hydra.run.dir={tmp_path / 'run'}",
                      cwd=tmp_path, full_error=True)
    assert full.returncode != 0 and "Traceback" in full.stderr
    assert "ValueError: config key model.tol must be >= 0" in full.stderr


@pytest.mark.slow
@pytest.mark.parametrize("module, absent", [
    ("hsmm_study.cli", ["pandas", "scipy", "matplotlib", "pybullet", "pingouin", "numba"]),
    ("hsmm_study.experiments.model_comparison", ["scipy.stats", "matplotlib", "pybullet",
                                                 "pingouin", "joblib"]),
    ("hsmm_study.experiments.noise_test", ["scipy.stats", "matplotlib", "pybullet"]),
])
def test_start_up_imports_only_what_it_uses(module, absent):
    """Issue 12: importing the CLI cost ~1.4 s (scipy.stats ~0.5 s for one t-test, paid again
    by every joblib worker). Which modules load is checked here; the time is measured with
    ``python -X importtime`` (README)."""
    code = f"import sys, {module}; print([m for m in {absent!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "[]"
