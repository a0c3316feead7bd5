"""Inspect one trained model: Gaussians over the follower's trajectories, transitions, durations.

A model (``model.kind``) of ``experiment.interaction`` is fitted on all its training
demonstrations (positions and velocities, seed ``seed``). States are numbered 1..K in
temporal order: by the mean normalised time (t / T) at which the Viterbi path of a
training demo first visits them (unvisited states last). Writes ``model_inspection.png`` (the
follower's training trajectories in ``experiment.plot_dims`` with each state's 2-SD
ellipse, the transition matrix heat map and the duration distributions),
``transition_matrix.csv`` and ``durations.csv``. Rows: per state ``temporal_rank``,
``mean_duration_frames`` and ``self_transition``; per state pair ``transition_probability``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from hsmm_study.config import ModelInspectionConfig
from hsmm_study.data.core import normalise_interaction
from hsmm_study.experiments import loading, runner
from hsmm_study.experiments.registry import Experiment
from hsmm_study.interaction.fitting import fit_model, n_states_for
from hsmm_study.models import inference
from hsmm_study.plotting import style
from hsmm_study.plotting.experiments import plot_durations, plot_gaussians, plot_transition_matrix
from hsmm_study.results import atomic_write_csv

#: The transition matrix in temporal order of the states.
TRANSITION_TABLE = "transition_matrix.csv"
#: Each state's duration pmf (one column per state, in temporal order).
DURATIONS_TABLE = "durations.csv"
#: The states' Gaussians, the transition matrix and the durations.
FIGURE = "model_inspection.png"


def temporal_order(params, sequences) -> list[int]:
    """States sorted by when the Viterbi path first visits them: the mean over training
    demos of the normalised time (t / T) of the first visit (unvisited states last)."""
    X = np.concatenate(sequences)
    lengths = [len(s) for s in sequences]
    path = inference.viterbi(params, inference.log_emission(params, X), lengths).states
    first_visits: dict[int, list[float]] = {}
    start = 0
    for n in lengths:
        demo_path = path[start:start + n]
        for k in np.unique(demo_path):
            first_visits.setdefault(int(k), []).append(np.argmax(demo_path == k) / max(n - 1, 1))
        start += n
    visited = {k: float(np.mean(v)) for k, v in first_visits.items()}
    unvisited = [k for k in range(params.n_states) if k not in visited]
    return sorted(visited, key=lambda k: (visited[k], k)) + unvisited


def duration_pmf(params, max_duration: int | None = None) -> np.ndarray:
    """Duration pmf (K, D): the HSMM's explicit one, or the HMM's geometric one."""
    if hasattr(params, "duration_logpmf"):
        return np.exp(params.duration_logpmf)
    stay = np.clip(np.diagonal(params.transition_matrix), 0.0, 1.0 - 1e-12)
    d = np.arange(1, (max_duration or 200) + 1)
    return (1.0 - stay)[:, None] * stay[:, None] ** (d[None, :] - 1)


def run(cfg: DictConfig, output_dir: Path) -> pd.DataFrame:
    """Fit and inspect the model; returns per-state tidy rows."""
    output_dir = Path(output_dir)
    exp = cfg.experiment
    dataset, obs = loading.load_observations(cfg, velocity=True)
    interaction = normalise_interaction(exp.interaction)  # "rocket" -> "rocket_fist_bump"
    if interaction not in obs.interactions:
        raise ValueError(f"experiment.interaction {exp.interaction!r} is not in the dataset; "
                         f"found {obs.interactions}")
    if not obs.has_follower:
        raise ValueError(f"model_inspection needs follower columns; dataset {dataset.name!r} "
                         "has none")
    plot_dims = [int(d) for d in exp.plot_dims]
    n_follower = obs.follower_dims.size
    if len(plot_dims) != 2 or any(not 0 <= d < n_follower for d in plot_dims):
        raise ValueError(f"experiment.plot_dims must be two follower dims in 0..{n_follower - 1}, "
                         f"found {plot_dims}")
    train = obs.train[interaction]
    n_states = n_states_for(cfg.model, interaction)
    params = fit_model(cfg.model, cfg.model.kind, train, n_states,
                       np.random.default_rng(np.random.SeedSequence(int(cfg.seed))),
                       feature_variance=obs.feature_variance)
    order = temporal_order(params, train)
    rank = {state: i + 1 for i, state in enumerate(order)}
    pmf = duration_pmf(params, max(len(s) for s in train))
    d = np.arange(1, pmf.shape[1] + 1)
    mean_duration = pmf @ d / pmf.sum(axis=1)

    rows = []
    for k in range(n_states):
        base = {"interaction": interaction, "model_kind": cfg.model.kind, "state": k,
                "rank": rank[k]}
        rows += [{**base, "metric": "temporal_rank", "value": float(rank[k])},
                 {**base, "metric": "mean_duration_frames", "value": float(mean_duration[k])},
                 {**base, "metric": "self_transition",
                  "value": float(params.transition_matrix[k, k])}]
        for j in range(n_states):
            rows.append({**base, "metric": "transition_probability", "to_state": j,
                         "value": float(params.transition_matrix[k, j])})
    results = runner.tidy(rows, cfg, dataset.name)

    labels = [f"state {rank[k]}" for k in order]
    transition = pd.DataFrame(params.transition_matrix[np.ix_(order, order)], index=labels,
                              columns=labels)
    atomic_write_csv(transition.reset_index(names="from_state"),
                     output_dir / TRANSITION_TABLE)
    durations = pd.DataFrame(pmf[order].T, columns=labels)
    durations.insert(0, "duration_frames", d)
    atomic_write_csv(durations, output_dir / DURATIONS_TABLE)


    from hsmm_study.data.loading import dataset_units

    unit = style.unit_suffix(dataset_units(cfg.dataset))
    # one panel per row: each is as wide as the report's text column allows
    fig, axes = style.new_figure(3, 1, figsize=(style.MAX_FIGURE_WIDTH, 13.0),
                                 gridspec_kw={"height_ratios": [1.3, 1.3, 0.8]})
    follower = [s[:, obs.follower_dims] for s in train]
    fdims = obs.follower_dims
    columns = obs.follower_columns
    plot_gaussians(follower, params.means[:, fdims], params.covariances[np.ix_(
        range(n_states), fdims, fdims)], order=order, dims=plot_dims,
        labels=tuple(f"{columns[d]}{unit}" for d in plot_dims), ax=axes[0, 0])
    axes[0, 0].set_title(f"{style.label(interaction)}: follower training trajectories and "
                         "states (2 SD)")
    plot_transition_matrix(params.transition_matrix, order=order, ax=axes[1, 0])
    axes[1, 0].set_title("transition probabilities (states in temporal order)")
    plot_durations(pmf, order=order, rate_hz=dataset.rate_hz, ax=axes[2, 0])
    axes[2, 0].set_title("state durations")
    style.save_figure(fig, output_dir / FIGURE)
    return results


def summary(results: pd.DataFrame, unit: str = "") -> pd.DataFrame:
    """Per state (temporal order): mean duration and self-transition."""
    table = results[results["metric"].isin(["mean_duration_frames", "self_transition"])]
    return table.pivot_table(index="rank", columns="metric", values="value").reset_index()


EXPERIMENT = Experiment(
    name="model_inspection", schema=ModelInspectionConfig, run=run, summary=summary,
    tables=(TRANSITION_TABLE, DURATIONS_TABLE), figures=(FIGURE,))
