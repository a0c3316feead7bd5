"""Regularisation sweep: prediction error and smoothness for each ``reg`` value.

Per repeat, one model per interaction (``model.kind``) is trained on a random batch for
every value in ``experiment.regs`` (the same batch and seed for all values), and predicts
every test demonstration. Metrics per reg, interaction and repeat: ``mse_position`` and
``mse_all`` (as in the model comparison) and ``jaggedness``, the mean absolute second
difference of the predicted follower positions over steps and dims (m per step², averaged
over test demos); ``jaggedness_truth`` is the same measure of the recorded follower.
Writes ``statistics.csv`` (:func:`statistics`: mean, SD, min, max over repeats per
interaction, reg and metric, and the paired comparison of every reg with the first of
``experiment.regs`` (the reference's 1e-2 by default) on the same batches: corrected
resampled t-test, mean difference with its 95 % CI, Welch's t beside it) and the
``regularisation`` figure: the first test demo of ``experiment.plot_interaction`` predicted
with each reg against the ground truth (repeat 0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import RegularisationConfig
from hsmm_study.data.observations import (
    Observations,
    batch_sequences,
    draw_batch,
    select_interactions,
)
from hsmm_study.experiments import loading, metrics, runner
from hsmm_study.experiments import statistics as stats
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_prediction
from hsmm_study.results import atomic_write_csv

#: Mean, SD, min, max per interaction, reg and metric, and each reg against the first.
STATISTICS_TABLE = "statistics.csv"
#: One prediction per reg.
FIGURE = "regularisation.png"


def _one_repeat(repeat: int, rng: np.random.Generator, cfg, obs: Observations, plot_name):
    exp = cfg.experiment
    model_seed = int(rng.integers(2**31))
    pos = obs.follower_position_dims
    rows, example = [], {}
    for name in obs.interactions:
        batch = batch_sequences(obs, name, draw_batch(obs, name, int(exp.batch_size), rng))
        truth = [s[:, obs.follower_dims] for s in obs.test[name]]
        truth_jag = float(np.mean([metrics.jaggedness(t[:, pos]) for t in truth]))
        design = {"n_train": len(batch), "n_test": len(truth)}
        for reg in exp.regs:
            params = fit_model(cfg.model, cfg.model.kind, batch,
                               n_states_for(cfg.model, name), model_seed, reg=float(reg),
                               feature_variance=obs.feature_variance)
            predictions = [metrics.predict(params, s, obs) for s in obs.test[name]]
            pairs = list(zip(predictions, truth, strict=True))
            values = {
                "mse_position": metrics.pooled_mse(pairs, pos),
                "mse_all": metrics.pooled_mse(pairs),
                "jaggedness": float(np.mean([metrics.jaggedness(p[:, pos]) for p in predictions])),
                "jaggedness_truth": truth_jag,
            }
            for metric, value in values.items():
                rows.append({"interaction": name, "model_kind": cfg.model.kind, "metric": metric,
                             "value": value, "reg": float(reg), "repeat": repeat, **design})
            if name == plot_name:
                example[f"reg={float(reg):g}"] = predictions[0]
                example["truth"] = truth[0]
    return rows, example


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the sweep; returns per-repeat tidy rows (key ``reg``)."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    regs = [float(r) for r in exp.regs]
    dataset, obs = loading.load_observations(cfg, velocity=True)
    obs = select_interactions(obs, exp.interactions)
    runner.warn_full_batches(obs, int(exp.batch_size), int(cfg.repeats))
    if not obs.has_follower:
        raise ValueError(f"regularisation needs follower columns; dataset {dataset.name!r} "
                         "has none")
    if exp.plot_interaction not in obs.interactions:
        raise ValueError(f"experiment.plot_interaction {exp.plot_interaction!r} is not among "
                         f"the interactions {obs.interactions}")
    outputs = runner.run_repeats(_one_repeat, int(cfg.repeats), int(cfg.seed), int(cfg.n_jobs),
                                 args=(cfg, obs, exp.plot_interaction), label="regularisation")
    results = runner.tidy([row for rows, _ in outputs for row in rows], cfg, dataset.name)
    atomic_write_csv(statistics(results, regs[0]), output_dir / STATISTICS_TABLE)
    example = outputs[0][1]
    truth = example.pop("truth")
    jag = (results[(results["metric"] == "jaggedness")
                   & (results["interaction"] == exp.plot_interaction)]
           .groupby("reg")["value"].mean())
    from hsmm_study.data.loading import dataset_units

    pos = obs.follower_position_dims
    _figure(truth, example, regs, jag, pos.tolist(), [obs.follower_columns[d] for d in pos],
            str(exp.plot_interaction), dataset.rate_hz, dataset_units(cfg.dataset), output_dir)
    return results


def _figure(truth, example: dict, regs, jag, dims, names, interaction: str, rate_hz,
            unit: str, output_dir: Path) -> None:
    """One panel per reg: ``example[label]`` (its prediction) of follower dims ``dims``
    against ``truth``, titled with the reg's mean jaggedness ``jag.loc[reg]``."""
    fig, axes = style.new_figure(len(regs), 1, figsize=(style.MAX_FIGURE_WIDTH, 2.8 * len(regs)),
                                 sharex=True)
    for ax, reg, (label, prediction) in zip(axes[:, 0], regs, example.items(), strict=True):
        plot_prediction(truth, {label: prediction}, dim=dims, rate_hz=rate_hz, ax=ax,
                        ylabel="follower position" + style.unit_suffix(unit), dim_names=names)
        ax.set_title(f"{style.label(interaction)}, {label}: jaggedness "
                     f"{jag.loc[reg]:.3g}{' ' + unit if unit else ''}/step²")
    style.save_figure(fig, output_dir / FIGURE)


#: The metrics of :data:`STATISTICS_TABLE`.
STATISTICS_METRICS = ("mse_position", "jaggedness", "jaggedness_truth")


def statistics(results: pd.DataFrame, against: float | None = None,
               alpha: float = 0.05) -> pd.DataFrame:
    """``statistics.csv``: mean, SD, min, max over repeats of :data:`STATISTICS_METRICS` per
    interaction, reg and metric, and the paired comparison of every reg with
    ``against`` (default: the first reg of ``results``) on the same batches
    (:func:`stats.describe_against`; lower is better: error and roughness). The regs of
    ``better`` and ``against`` are written as numbers (``better`` as text, e.g. ``0.001``).
    ``jaggedness_truth`` does not depend on reg, so its tests are undefined (NaN)."""
    keep = results[results["metric"].isin(STATISTICS_METRICS)]
    if against is None:
        against = float(keep["reg"].iloc[0])
    if float(against) not in set(keep["reg"].astype(float)):
        raise ValueError(f"against={against} is not among the regs "
                         f"{sorted(keep['reg'].unique())}")
    return stats.describe_against(keep, group="reg", against=float(against), alpha=alpha,
                                  keys=("interaction", "model_kind", "metric"))


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """Mean MSE and jaggedness per reg over interactions and repeats."""
    keep = results[results["metric"].isin(["mse_position", "jaggedness", "jaggedness_truth"])]
    return keep.pivot_table(index="reg", columns="metric", values="value",
                            aggfunc="mean").reset_index()


EXPERIMENT = Experiment(
    name="regularisation", schema=RegularisationConfig, run=run, summary=summary,
    tables=(STATISTICS_TABLE,), figures=(FIGURE,), repeated=True)
