"""HSMM vs HMM when the leader carries no information: only timing can predict the follower.

Per repeat, every leader value of the training batch and of the test demonstrations is
replaced by independent Gaussian noise with SD ``experiment.noise_scale`` times that leader
dim's SD over the training data (mean: the dim's training mean), and an HSMM and an HMM
per interaction (same states, reg, batch) predict the follower of every test demo from the
noise. Metrics as in the model comparison (``mse_position``, ``mse_all``, pooled over test
steps). The paired comparison of the HMM with the HSMM (same batch and noise per repeat;
corrected resampled t-test with the mean difference and its 95 % CI, Welch's t beside it;
:mod:`hsmm_study.experiments.statistics`; and the sign-flip test over test demos from
``demo_errors.csv``, each test demo's own MSE) per interaction and averaged goes to
``statistics.csv`` whichever way it comes out; ``noise_test.png`` shows the bars,
``noise_test_example.png`` an example prediction of both models against the ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import NoiseTestConfig
from hsmm_study.data.observations import (
    Observations,
    batch_sequences,
    draw_batch,
    select_interactions,
)
from hsmm_study.experiments import loading, metrics, runner
from hsmm_study.experiments import statistics as stats
from hsmm_study.experiments.model_comparison import demo_errors
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_noise_test, plot_prediction
from hsmm_study.results import atomic_write_csv

#: HSMM vs HMM per interaction and averaged (the tests of :func:`statistics`).
STATISTICS_TABLE = "statistics.csv"
#: Each test demo's own MSE per model, metric and repeat.
DEMO_ERRORS_TABLE = "demo_errors.csv"
#: The bars and an example prediction.
FIGURE = "noise_test.png"
#: One test demonstration's follower predicted by both models against the recorded one.
EXAMPLE_FIGURE = "noise_test_example.png"

MODELS = ("hsmm", "hmm")


def replace_leader(sequences, obs: Observations, mean: np.ndarray, sd: np.ndarray,
                   rng: np.random.Generator):
    """Copies of ``sequences`` whose leader dims are drawn from N(mean, sd²) per dim."""
    out = []
    for seq in sequences:
        noisy = np.array(seq, dtype=float)
        noisy[:, obs.leader_dims] = rng.normal(mean, sd, size=(len(seq), obs.leader_dims.size))
        out.append(noisy)
    return out


def _one_repeat(repeat: int, rng: np.random.Generator, cfg, obs: Observations):
    exp = cfg.experiment
    model_seed = int(rng.integers(2**31))
    rows, demo_rows, example = [], [], None
    for name in obs.interactions:
        batch = batch_sequences(obs, name, draw_batch(obs, name, int(exp.batch_size), rng))
        stacked = np.concatenate(batch)[:, obs.leader_dims]
        mean = stacked.mean(axis=0)
        sd = float(exp.noise_scale) * np.maximum(stacked.std(axis=0), 1e-9)
        train = replace_leader(batch, obs, mean, sd, rng)
        test = replace_leader(obs.test[name], obs, mean, sd, rng)
        truth = [s[:, obs.follower_dims] for s in obs.test[name]]
        design = {"n_train": len(batch), "n_test": len(test)}
        predictions = {}
        for kind in MODELS:
            params = fit_model(cfg.model, kind, train, n_states_for(cfg.model, name),
                               model_seed, feature_variance=obs.feature_variance)
            predictions[kind] = [metrics.predict(params, s, obs) for s in test]
            pairs = list(zip(predictions[kind], truth, strict=True))
            positions = metrics.pooled_mse(pairs, obs.follower_position_dims)
            for metric, value in (("mse_position", positions),
                                  ("mse_all", metrics.pooled_mse(pairs))):
                rows.append({"interaction": name, "approach": kind, "metric": metric,
                             "value": value, "repeat": repeat, **design})
            for metric, values in demo_errors(pairs, obs, ("mse_position", "mse_all")).items():
                demo_rows.extend({"interaction": name, "approach": kind, "metric": metric,
                                  "demo": demo, "repeat": repeat, "value": value}
                                 for demo, value in enumerate(values))
        if example is None:
            example = {"interaction": name, "truth": truth[0],
                       **{kind: predictions[kind][0] for kind in MODELS}}
    return rows, demo_rows, example


def statistics(results: pd.DataFrame, alpha: float, demo_table: pd.DataFrame | None = None,
               seed: int = 0) -> pd.DataFrame:
    """HMM against HSMM: mean/SD/min/max and the paired comparison (corrected resampled t,
    Welch's t beside it), per interaction and averaged; with the per-demo errors
    ``demo_table`` also the sign-flip test over test demos."""
    return stats.compare_approaches(results, against="hsmm", alpha=alpha,
                                   demo_errors=demo_table, random_state=seed)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the noise test; returns per-repeat tidy rows."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    dataset, obs = loading.load_observations(cfg, velocity=True)
    obs = select_interactions(obs, exp.interactions)
    if not obs.has_follower:
        raise ValueError(f"noise_test needs follower columns; dataset {dataset.name!r} has none")
    outputs = runner.run_repeats(_one_repeat, int(cfg.repeats), int(cfg.seed), int(cfg.n_jobs),
                                 args=(cfg, obs), label="noise_test")
    results = runner.tidy([row for rows, _, _ in outputs for row in rows], cfg, dataset.name)
    demo_table = pd.DataFrame([row for _, rows, _ in outputs for row in rows])
    table = statistics(results, float(exp.alpha), demo_table, seed=int(cfg.seed))
    atomic_write_csv(table, output_dir / STATISTICS_TABLE)
    atomic_write_csv(demo_table, output_dir / DEMO_ERRORS_TABLE)

    from hsmm_study.data.loading import dataset_units

    dim = int(obs.follower_position_dims[0])
    _figures(table, outputs[0][2], obs.follower_columns[dim], dim, dataset.rate_hz,
             dataset_units(cfg.dataset), output_dir)
    return results


def _figures(table: pd.DataFrame, example: dict, column: str, dim: int, rate_hz, unit: str,
             output_dir: Path) -> None:
    """The bars of ``table`` and the ``example`` prediction of follower dim ``dim``
    (named ``column``) of repeat 0."""
    fig, axes = style.new_figure(figsize=(style.MAX_FIGURE_WIDTH, 4.2))
    plot_noise_test(table, ax=axes[0, 0], unit=unit)
    style.save_figure(fig, output_dir / FIGURE)
    fig, axes = style.new_figure(figsize=(style.MAX_FIGURE_WIDTH, 3.8))
    plot_prediction(example["truth"], {k: example[k] for k in MODELS}, dim=dim,
                    rate_hz=rate_hz, ax=axes[0, 0],
                    ylabel=f"{column}{style.unit_suffix(unit)}", dim_names=[column])
    axes[0, 0].set_title(f"{style.label(example['interaction'])}: first test demo, repeat 0")
    style.save_figure(fig, output_dir / EXAMPLE_FIGURE)


def headline(results: pd.DataFrame, unit: str = "") -> list[dict]:
    """Position MSE of HSMM and HMM (average over interactions), the HMM's mean difference
    from the HSMM with its 95 % CI, the corrected resampled t-test's p and Welch's p."""
    table = statistics(results, alpha=0.05)
    avg = table[(table["interaction"] == "average") & (table["metric"] == "mse_position")]
    quantity = f"position MSE{style.unit_suffix(unit, 2)}"
    rows = [{"experiment": "noise_test", "quantity": f"{r.approach}: {quantity}",
             "value": float(r.mean)} for r in avg.itertuples()]
    return rows + stats.headline_differences(table, "noise_test", quantity)


#: The printed summary: mean position MSE per approach (model kind) and interaction.
summary = stats.mean_mse_per_approach


EXPERIMENT = Experiment(
    name="noise_test", schema=NoiseTestConfig, run=run, summary=summary, headline=headline,
    tables=(STATISTICS_TABLE, DEMO_ERRORS_TABLE), figures=(FIGURE, EXAMPLE_FIGURE),
    repeated=True)
