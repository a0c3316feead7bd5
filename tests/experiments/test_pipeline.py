"""The shared pieces: metrics, seeds, parallel repeats, statistics."""

import io
import logging
import sys

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from hsmm_study.config import ModelConfig
from hsmm_study.experiments import metrics, runner
from hsmm_study.experiments import statistics as stats
from hsmm_study.interaction import fitting


def test_pooled_mse_weights_every_step_and_dim_equally():
    a_pred, a_true = np.zeros((2, 2)), np.array([[1.0, 1.0], [1.0, 1.0]])  # 4 terms, SSE 4
    b_pred, b_true = np.zeros((1, 2)), np.array([[3.0, 0.0]])  # 2 terms, SSE 9
    assert metrics.pooled_mse([(a_pred, a_true), (b_pred, b_true)]) == pytest.approx(13 / 6)
    pairs = [(a_pred, a_true), (b_pred, b_true)]
    assert metrics.pooled_mse(pairs, dims=[1]) == pytest.approx(2 / 3)


def test_jaggedness_is_the_mean_absolute_second_difference():
    t = np.arange(10.0)
    smooth = np.column_stack([2 * t, t**2])  # second differences 0 and 2
    assert metrics.jaggedness(smooth) == pytest.approx(1.0)
    zigzag = np.column_stack([(-1.0) ** t])  # second differences +-4
    assert metrics.jaggedness(zigzag) == pytest.approx(4.0)
    with pytest.raises(ValueError, match="at least 3 steps"):
        metrics.jaggedness(np.zeros((2, 1)))


def _draw(repeat, rng, scale):
    return repeat, float(rng.normal()) * scale


@pytest.mark.slow
def test_repeats_are_seeded_and_independent_of_n_jobs():
    serial = runner.run_repeats(_draw, 4, seed=11, n_jobs=1, args=(2.0,))
    parallel = runner.run_repeats(_draw, 4, seed=11, n_jobs=-1, args=(2.0,))
    assert serial == parallel
    assert [r for r, _ in serial] == [0, 1, 2, 3]
    assert len({v for _, v in serial}) == 4
    other = runner.run_repeats(_draw, 4, seed=12, n_jobs=1, args=(2.0,))
    assert other != serial
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        runner.run_repeats(_draw, 0, seed=1, n_jobs=1)
    with pytest.raises(ValueError, match="n_jobs must be .* found 0"):
        runner.run_repeats(_draw, 2, seed=1, n_jobs=0)


def _pid(repeat, rng):
    import os

    return os.getpid()


def test_all_cores_means_the_cpus_this_process_may_use(monkeypatch):
    """n_jobs=-1 counts the CPUs of the process's affinity (a Slurm job's allocation), not
    the node's: with one usable CPU of 64 the repeats run in this process."""
    import os

    monkeypatch.setattr(runner.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    monkeypatch.setattr(runner.os, "cpu_count", lambda: 64)
    assert runner.usable_cpus() == 1
    assert runner.run_repeats(_pid, 3, seed=0, n_jobs=-1) == [os.getpid()] * 3


def test_n_states_per_interaction_or_one_for_all():
    cfg = OmegaConf.structured(ModelConfig)
    assert fitting.n_states_for(cfg, "rocket_fist_bump") == 8
    assert fitting.n_states_for(cfg, "parachute_fist_bump") == 3
    cfg.n_states = 5
    assert fitting.n_states_for(cfg, "rocket_fist_bump") == 5
    cfg.n_states = None
    with pytest.raises(ValueError, match="no entry for 'bow'"):
        fitting.n_states_for(cfg, "bow")


def test_describe_against_reference_and_undefined_tests():
    rows = [{"interaction": "x", "metric": "m", "approach": m, "value": v, "repeat": r}
            for m, values in {"ref": [1.0, 2.0, 3.0], "alt": [4.0, 6.0, 8.0],
                              "const": [5.0, 5.0, 5.0]}.items()
            for r, v in enumerate(values)]
    design = {"n_train": 10, "n_test": 2}
    table = stats.describe_against(pd.DataFrame(rows), "approach", "ref", alpha=0.05,
                                   design=design)
    alt = table.set_index("approach").loc["alt"]
    assert (alt["mean"], alt["sd"], alt["min"], alt["max"]) == (6.0, 2.0, 4.0, 8.0)
    assert 0 < alt["p_welch"] < 0.1
    # paired differences 3, 4, 5: mean 4, var 1, se sqrt(1/3 + 2/10)
    assert alt["t"] == pytest.approx(4.0 / np.sqrt(1 / 3 + 0.2), rel=1e-12)
    assert alt["df"] == 2 and alt["better"] == "ref"
    const = table.set_index("approach").loc["const"]
    assert const["p_welch"] < 0.05  # one sample varies: Welch is defined
    assert const["t"] == pytest.approx(3.0 / np.sqrt((1 / 3 + 0.2) * 1.0), rel=1e-12)
    assert np.isnan(stats.welch_t_test([1.0, 1.0], [2.0, 2.0])[1])  # both constant: undefined
    assert np.isnan(table.set_index("approach").loc["ref", "p"])
    # without a design (no n_train/n_test columns nor argument) the primary test is undefined
    bare = stats.describe_against(pd.DataFrame(rows), "approach", "ref", alpha=0.05)
    assert np.isnan(bare.set_index("approach").loc["alt", "p"])
    assert bare.set_index("approach").loc["alt", "better"] == "none"


def test_average_over_interactions_per_repeat():
    rows = pd.DataFrame({"interaction": ["a", "b", "a", "b"], "approach": "m", "metric": "mse",
                         "value": [1.0, 3.0, 5.0, 9.0], "repeat": [0, 0, 1, 1]})
    averaged = stats.average_over_interactions(rows, by=("approach", "metric"))
    assert averaged["value"].tolist() == [2.0, 7.0]
    assert set(averaged["interaction"]) == {"average"}


def test_a_demo_shorter_than_its_states_is_named_before_any_fit(tiny_config, tmp_path):
    from hsmm_study.experiments import model_comparison

    cfg = tiny_config("experiment=model_comparison", "model.n_states=400")
    with pytest.raises(ValueError, match=r"demo 'synthetic-hand_wave-000' has \d+ frames; "
                                         r"n_states=400 needs at least 400"):
        model_comparison.run(cfg, tmp_path)


# --- issue 12: progress on a terminal, one log line per repeat -----------------------------

class _Terminal(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self._tty = tty

    def isatty(self) -> bool:
        return self._tty


def _square(repeat, rng):
    return repeat * repeat


@pytest.mark.parametrize("tty", [True, False])
def test_repeats_show_a_progress_bar_only_on_a_terminal(tty, monkeypatch, caplog):
    from hsmm_study.experiments.runner import run_repeats

    stderr = _Terminal(tty)
    monkeypatch.setattr(sys, "stderr", stderr)
    caplog.set_level(logging.INFO)
    assert run_repeats(_square, 3, seed=0, n_jobs=1) == [0, 1, 4]
    assert ("repeat:" in stderr.getvalue() and "/3" in stderr.getvalue()) is tty
    assert stderr.getvalue() == "" or tty
    assert sum("repeat" in r.message and "done in" in r.message for r in caplog.records) == 3


def test_sweep_progress_counts_the_jobs_of_a_multirun(monkeypatch):
    from omegaconf import OmegaConf

    from hsmm_study.cli import SweepProgress

    config = OmegaConf.create({"hydra": {
        "overrides": {"task": ["seed=1,2,3", "model.reg=0.1,0.2", "repeats=2"]},
        "sweeper": {"params": {"model.n_iter": "5,10"}},
        "launcher": {"_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"},
    }})
    assert SweepProgress._n_jobs(config) == 12
    stderr = _Terminal(True)
    monkeypatch.setattr(sys, "stderr", stderr)
    progress = SweepProgress()
    progress.on_multirun_start(config)
    for _ in range(12):
        progress.on_job_end(config, None)
    progress.on_multirun_end(config)
    assert "12/12" in stderr.getvalue()
