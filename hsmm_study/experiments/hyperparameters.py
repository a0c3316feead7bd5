"""The hyperparameter table: states and reg per interaction, and the scores behind them.

For every interaction: the configured ``n_states`` and ``reg`` (rows without ``n_states``
key), and the model-selection scores of ``hsmm_study.models.selection`` for every
value of ``experiment.n_states_grid`` (``model.kind`` fitted on all training demos, scored
on them and on the test demos): ``log_likelihood``, ``bic`` and ``heldout_log_likelihood``
(key ``n_states``), plus ``best_n_states_bic`` (lowest BIC) and
``best_n_states_heldout`` (highest held-out log-likelihood). Writes
``hyperparameters.csv`` (one row per interaction, with its train/test demo counts),
``feature_variance.csv`` (each feature's training variance) and ``selection_scores.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import HyperparametersConfig
from hsmm_study.data.observations import Observations, select_interactions
from hsmm_study.experiments import loading, runner
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import model_kwargs, n_states_for
from hsmm_study.models.selection import select_n_states
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_selection_scores
from hsmm_study.results import atomic_write_csv

#: One row per interaction: the configured and the data-selected numbers of states.
HYPERPARAMETERS_TABLE = "hyperparameters.csv"
#: BIC and held-out log-likelihood per number of states.
FIGURE = "selection_scores.png"
#: One row per observation feature: its variance over every training sequence (the scale of
#: ``model.reg_scale=data``), in the data's units squared (velocities per frame or second).
FEATURE_VARIANCE_TABLE = "feature_variance.csv"

SCORES = ("log_likelihood", "bic", "heldout_log_likelihood")


def _scores(cfg, obs: Observations, name: str, grid: list[int], seed: int) -> pd.DataFrame:
    model_cfg = cfg.model
    kwargs = dict(random_state=seed,
                  **model_kwargs(model_cfg, feature_variance=obs.feature_variance))
    if model_cfg.kind == "hsmm":
        kwargs.update(duration_model=str(model_cfg.duration_model),
                      max_duration=None if model_cfg.max_duration is None
                      else int(model_cfg.max_duration))
    train, test = obs.train[name], obs.test[name]
    table = select_n_states(np.concatenate(train), [len(s) for s in train], grid,
                            model=str(model_cfg.kind), X_val=np.concatenate(test),
                            lengths_val=[len(s) for s in test], **kwargs)
    return table[table["metric"].isin(SCORES)]


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Build the table; returns tidy rows (scores keyed by ``n_states``)."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    grid = sorted({int(k) for k in exp.n_states_grid})
    if not grid or grid[0] < 1:
        raise ValueError(f"experiment.n_states_grid must hold positive integers, found {grid}")
    dataset, obs = loading.load_observations(cfg, velocity=True)
    obs = select_interactions(obs, exp.interactions)
    rows, wide = [], []
    seed = int(np.random.SeedSequence(int(cfg.seed)).generate_state(1)[0])
    for name in obs.interactions:
        n_states, reg = n_states_for(cfg.model, name), float(cfg.model.reg)
        kind = str(cfg.model.kind)
        rows += [{"interaction": name, "model_kind": kind, "metric": "n_states",
                  "value": float(n_states)},
                 {"interaction": name, "model_kind": kind, "metric": "reg", "value": reg}]
        scores = _scores(cfg, obs, name, grid, seed)
        for r in scores.itertuples():
            rows.append({"interaction": name, "model_kind": kind, "metric": r.metric,
                         "value": r.value, "n_states": int(r.n_states)})
        by_metric = scores.pivot(index="n_states", columns="metric", values="value")
        best_bic = int(by_metric["bic"].idxmin())
        best_heldout = int(by_metric["heldout_log_likelihood"].idxmax())
        rows += [{"interaction": name, "model_kind": kind, "metric": "best_n_states_bic",
                  "value": float(best_bic)},
                 {"interaction": name, "model_kind": kind,
                  "metric": "best_n_states_heldout", "value": float(best_heldout)}]
        wide.append({"interaction": name, "n_states": n_states, "reg": reg,
                     "best_n_states_bic": best_bic, "best_n_states_heldout": best_heldout,
                     "n_train": len(obs.train[name]), "n_test": len(obs.test[name])})
    results = runner.tidy(rows, cfg, dataset.name)
    atomic_write_csv(pd.DataFrame(wide), output_dir / HYPERPARAMETERS_TABLE)
    atomic_write_csv(pd.DataFrame({"feature": list(obs.columns),
                                   "velocity": [c.endswith("_vel") for c in obs.columns],
                                   "variance": obs.feature_variance}),
                     output_dir / FEATURE_VARIANCE_TABLE)

    scored = results.dropna(subset=["n_states"])
    fig, axes = style.new_figure(2, 1, figsize=(style.MAX_FIGURE_WIDTH, 6.5), sharex=True)
    plot_selection_scores(scored, "bic", ax=axes[0, 0])
    plot_selection_scores(scored, "heldout_log_likelihood", ax=axes[1, 0])
    axes[0, 0].set_xlabel("")
    style.save_figure(fig, output_dir / FIGURE)
    return results


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """Configured and data-selected states per interaction."""
    keep = ["n_states", "reg", "best_n_states_bic", "best_n_states_heldout"]
    table = results[results["metric"].isin(keep) & results["n_states"].isna()]
    return table.pivot_table(index="interaction", columns="metric", values="value",
                             sort=False).reset_index()


EXPERIMENT = Experiment(
    name="hyperparameters", schema=HyperparametersConfig, run=run, summary=summary,
    tables=(HYPERPARAMETERS_TABLE, FEATURE_VARIANCE_TABLE), figures=(FIGURE,))
