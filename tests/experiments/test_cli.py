"""The console script: single runs, joblib and submitit multiruns, resume, collect."""

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from hsmm_study.cli import run_job
from hsmm_study.results import MANIFEST_FILE, RESULTS_FILE, collect, is_complete
from tests.experiments.conftest import compose_config

REPO = Path(__file__).resolve().parents[2]
#: The cheapest job: one small fit per run.
CHEAP = ["experiment=model_inspection", "dataset.n_demos_per_interaction=3", "model.n_iter=3"]


def hsmm_study(*args, cwd):
    """Run ``python -m hsmm_study.cli ARGS`` in ``cwd`` (not the repo: any folder works)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "1"}
    return subprocess.run([sys.executable, "-m", "hsmm_study.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def _jobs(sweep_dir: Path) -> list[Path]:
    return sorted(p.parent for p in sweep_dir.glob("*/.hydra"))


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
    # config in the same folder runs again.
    before = (run_dir / MANIFEST_FILE).read_bytes()
    assert run_job(compose_config(CHEAP), run_dir) is None
    assert (run_dir / MANIFEST_FILE).read_bytes() == before
    rerun = run_job(compose_config([*CHEAP, "seed=5"]), run_dir)
    assert set(rerun["seed"]) == {5}
    assert (run_dir / MANIFEST_FILE).read_bytes() != before


def test_misspelt_override_fails_before_running_and_lists_valid_keys(tmp_path):
    out = hsmm_study("experiment=model_inspection", "experiment.interactoin=rocket",
                     f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert out.returncode == 2
    assert "'experiment.interactoin' does not exist" in out.stderr
    assert "valid keys there: interaction, name, plot_dims" in out.stderr
    assert not (tmp_path / "run").exists()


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
