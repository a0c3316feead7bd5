"""Model comparison: which model predicts the follower best from the leader?

Per repeat, a random batch of ``experiment.batch_size`` training demonstrations per
interaction (all of them when fewer) trains each approach, and every test demonstration is
predicted from its leader alone:

* ``hsmm``: one HSMM per interaction on positions and velocities (the method);
* ``position_only``: the same on positions only;
* ``single_model``: one HSMM over the batches of all interactions (positions and velocities);
* ``hmm``: one HMM per interaction on positions and velocities;
* ``mean_trajectory``: a baseline that ignores the leader: the training batch's frame-wise
  mean follower trajectory (aligned at the first frame, each demo held at its last frame).

Rows carry the design of the comparison: ``n_train`` (the batch size actually drawn for the
interaction, the same for every approach; ``single_model`` trains on the batches of every
interaction but is compared per interaction) and ``n_test`` (the interaction's test demos).

Metrics (per approach, interaction and repeat), pooled over all steps of all test demos of
the interaction: ``mse_position = sum_{demos, t, j} (yhat_tj - y_tj)^2 / (N_steps * d)``
over the follower's position dims (m² for metric data), and ``mse_all`` over every follower
dim of the model (positions and velocities, per-frame velocity units; not reported for
``position_only``, whose follower block has positions only).

Writes ``statistics.csv`` (mean, SD, min, max and the paired comparison with ``hsmm`` per
approach x interaction and the average over interactions: the corrected resampled t-test,
mean difference with its 95 % CI, relative difference, Welch's t beside it, and the
sign-flip test over test demos; see :mod:`hsmm_study.experiments.statistics`),
``demo_errors.csv`` (each test demo's own MSE per approach, metric and repeat) and
``model_comparison.png``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import ModelComparisonConfig
from hsmm_study.data.observations import (
    Observations,
    build_observations,
    draw_batch,
    feature_spec,
    select_interactions,
)
from hsmm_study.experiments import loading, metrics, runner
from hsmm_study.experiments import statistics as stats
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_model_comparison
from hsmm_study.results import atomic_write_csv

logger = logging.getLogger(__name__)
#: The statistics table: per approach x interaction (and averaged) against ``hsmm``.
STATISTICS_TABLE = "statistics.csv"
#: Each test demo's own MSE per approach, metric and repeat.
DEMO_ERRORS_TABLE = "demo_errors.csv"
#: The bar chart of the position MSE per approach.
FIGURE = "model_comparison.png"
#: The approach the others are compared with: the method itself.
HSMM = "hsmm"
BASELINE = "mean_trajectory"


def mean_trajectory(sequences, n_steps: int) -> np.ndarray:
    """Frame-wise mean of ``sequences`` aligned at their first frame, each held at its last
    frame beyond its end, for ``n_steps`` frames (uses neither the leader nor the test
    demo's length)."""
    held = [seq[np.minimum(np.arange(n_steps), len(seq) - 1)] for seq in sequences]
    return np.mean(held, axis=0)


def _errors(pairs, obs: Observations, position_only: bool) -> dict[str, float]:
    out = {"mse_position": metrics.pooled_mse(pairs, obs.follower_position_dims)}
    if not position_only:
        out["mse_all"] = metrics.pooled_mse(pairs)
    return out


def demo_errors(pairs, obs: Observations, metric_names) -> dict[str, list[float]]:
    """Per test demo, the MSE over its own steps: ``{metric: [one value per pair]}`` for
    ``mse_position`` and ``mse_all`` (those in ``metric_names``)."""
    dims = {"mse_position": obs.follower_position_dims, "mse_all": None}
    out = {}
    for metric in metric_names:
        errors = [metrics.squared_errors(p, t, dims[metric]) for p, t in pairs]
        out[metric] = [sse / n for sse, n in errors]
    return out


def _key(approach: str, name: str, batches: dict) -> tuple:
    """The task of ``approach`` on interaction ``name``: ``(approach, name, batch)``; for
    ``single_model`` the one fit on every interaction's batch, ``(approach, None, batches)``."""
    if approach == "single_model":
        return approach, None, tuple(batches.values())
    return approach, name, batches[name]


def _plan(repeat: int, rng: np.random.Generator, cfg, obs_pv, obs_p, approaches):
    """One batch of demo indices per interaction, shared by all approaches of the repeat,
    and the repeat's tasks (:func:`_key`). The fits are deterministic given the data, so
    the generator draws only the batches."""
    batch_size = int(cfg.experiment.batch_size)
    batches = {name: tuple(draw_batch(obs_pv, name, batch_size, rng))
               for name in obs_pv.interactions}
    return batches, [_key(a, name, batches) for a in approaches for name in obs_pv.interactions]


def _single_model_states(cfg, interactions) -> int:
    if cfg.experiment.single_model_n_states is not None:
        return int(cfg.experiment.single_model_n_states)
    return sum(n_states_for(cfg.model, n) for n in interactions)


def _train(obs: Observations, name, batch) -> list[np.ndarray]:
    """The training sequences of a task: of ``name`` at ``batch``, or (``name`` None) of
    every interaction at its batch in ``batch``."""
    if name is None:
        return [obs.train[n][i] for n, indices in zip(obs.interactions, batch, strict=True)
                for i in indices]
    return [obs.train[name][i] for i in batch]


def _evaluate(predictions, obs: Observations, name: str, position_only: bool):
    """Pooled and per-demo errors of ``predictions`` of the test demos of ``name``."""
    truths = [s[:, obs.follower_dims] for s in obs.test[name]]
    pairs = list(zip(predictions, truths, strict=True))
    errors = _errors(pairs, obs, position_only)
    return errors, demo_errors(pairs, obs, errors)


def _work(key, cfg, obs_pv, obs_p, approaches):
    """One task of :func:`_plan`: the errors of one fit, ``{interaction: (errors, demo
    errors)}`` (every interaction for ``single_model``, else the key's)."""
    approach, name, batch = key
    obs = obs_p if approach == "position_only" else obs_pv
    train = _train(obs, name, batch)
    if approach == BASELINE:
        follower_train = [s[:, obs.follower_dims] for s in train]
        predictions = [mean_trajectory(follower_train, len(t)) for t in obs.test[name]]
        return {name: _evaluate(predictions, obs, name, False)}
    kind = "hmm" if approach == "hmm" else "hsmm"
    n_states = (_single_model_states(cfg, obs.interactions) if name is None
                else n_states_for(cfg.model, name))
    params = fit_model(cfg.model, kind, train, n_states, 0,
                       feature_variance=obs.feature_variance)
    return {n: _evaluate([metrics.predict(params, s, obs) for s in obs.test[n]], obs, n,
                         approach == "position_only")
            for n in (obs.interactions if name is None else [name])}


def _cost(key, cfg, obs_pv, obs_p, approaches) -> float:
    """A task's rough cost (:func:`runner.fit_cost`; the baseline's: its frames)."""
    approach, name, batch = key
    lengths = [len(s) for s in _train(obs_pv, name, batch)]
    if approach == BASELINE:
        return float(sum(lengths))
    n_states = (_single_model_states(cfg, obs_pv.interactions) if name is None
                else n_states_for(cfg.model, name))
    return runner.fit_cost("hmm" if approach == "hmm" else "hsmm", lengths, n_states)


def _assemble(repeat: int, batches, results, cfg, obs_pv, obs_p, approaches):
    """The repeat's rows and per-demo rows from its tasks' errors."""
    rows, demo_rows = [], []
    for approach in approaches:
        for name in obs_pv.interactions:
            errors, per_demo = results[_key(approach, name, batches)][name]
            design = {"n_train": len(batches[name]), "n_test": len(obs_pv.test[name])}
            rows.extend({"interaction": name, "approach": approach, "metric": metric,
                         "value": value, "repeat": repeat, **design}
                        for metric, value in errors.items())
            for metric, values in per_demo.items():
                demo_rows.extend({"interaction": name, "approach": approach, "metric": metric,
                                  "demo": demo, "repeat": repeat, "value": value}
                                 for demo, value in enumerate(values))
    return rows, demo_rows


#: A repeat as tasks (:func:`runner.run_planned`): every distinct fit once per run.
REPEAT = runner.Planned(_plan, _work, _assemble, _cost)


def _one_repeat(repeat: int, rng: np.random.Generator, cfg, obs_pv, obs_p, approaches):
    """Rows and per-demo rows of one repeat, computed on its own."""
    return REPEAT.one_repeat(repeat, rng, cfg, obs_pv, obs_p, approaches)


def statistics(results: pd.DataFrame, alpha: float, demo_table: pd.DataFrame | None = None,
               seed: int = 0) -> pd.DataFrame:
    """Mean/SD/min/max and the paired comparison with ``hsmm`` (corrected resampled t, with
    Welch's t beside it), per interaction and averaged (:func:`stats.compare_approaches`); with
    the per-demo errors ``demo_table`` also the sign-flip test over test demos."""
    return stats.compare_approaches(results, against=HSMM, alpha=alpha, demo_errors=demo_table,
                                random_state=seed)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Run the comparison; returns the per-repeat tidy results."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    approaches = list(exp.approaches)
    if HSMM not in approaches:
        raise ValueError(f"experiment.approaches must include {HSMM!r}, found {approaches}")
    dataset, obs_pv = loading.load_observations(cfg, velocity=True)
    obs_pv = select_interactions(obs_pv, exp.interactions)
    if not obs_pv.has_follower:
        raise ValueError(f"model_comparison needs follower columns; dataset {dataset.name!r} "
                         "has none (choose a dataset with a follower)")
    runner.warn_full_batches(obs_pv, int(exp.batch_size), int(cfg.repeats))
    obs_p = select_interactions(build_observations(
        dataset, feature_spec(cfg.features, dataset, velocity=False)), exp.interactions)
    per_repeat = runner.run_planned(REPEAT, int(cfg.repeats), int(cfg.seed), int(cfg.n_jobs),
                                    args=(cfg, obs_pv, obs_p, approaches), label="model_comparison")
    results = runner.tidy([row for rows, _ in per_repeat for row in rows], cfg, dataset.name)
    demo_table = pd.DataFrame([row for _, rows in per_repeat for row in rows])
    table = statistics(results, float(exp.alpha), demo_table, seed=int(cfg.seed))
    atomic_write_csv(table, output_dir / STATISTICS_TABLE)
    atomic_write_csv(demo_table, output_dir / DEMO_ERRORS_TABLE)
    _figure(table, output_dir, cfg)
    return results


def _figure(table: pd.DataFrame, output_dir: Path, cfg) -> None:
    from hsmm_study.data.loading import dataset_units

    fig, axes = style.new_figure(figsize=(style.MAX_FIGURE_WIDTH, 4.2))
    plot_model_comparison(table, metric="mse_position", ax=axes[0, 0],
                          unit=dataset_units(cfg.dataset))
    style.save_figure(fig, output_dir / FIGURE)


def headline(results: pd.DataFrame, unit: str = "") -> list[dict]:
    """Mean position MSE per approach over interactions and repeats, and per approach its
    mean difference from ``hsmm`` (average over interactions) with the 95 % CI and the
    corrected resampled t-test's p; ``unit`` is the dataset's (the MSE's is its square)."""
    table = results[results["metric"] == "mse_position"]
    quantity = f"position MSE{style.unit_suffix(unit, 2)}"
    rows = [{"experiment": "model_comparison", "quantity": f"{approach}: {quantity}",
             "value": float(block["value"].mean())}
            for approach, block in table.groupby("approach", sort=False)]
    return rows + stats.headline_differences(statistics(table, alpha=0.05),
                                             "model_comparison", quantity)


#: The printed summary: mean position MSE per approach and interaction.
summary = stats.mean_mse_per_approach


EXPERIMENT = Experiment(
    name="model_comparison", schema=ModelComparisonConfig, run=run, summary=summary,
    headline=headline, tables=(STATISTICS_TABLE, DEMO_ERRORS_TABLE), figures=(FIGURE,),
    repeated=True)
