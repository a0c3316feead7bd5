"""Figures of the experiments: every function is ``plot_*(data, ..., ax=None) -> Axes``.

They draw only; the experiments and the report decide where figures go. Colours come from
:mod:`hsmm_study.plotting.style`, one per approach/model in every figure.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.plotting.style import colour, cycle_colour


def _axes(ax):
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(8, 4), layout="constrained").subplots()
    return ax


def _tick(name: str) -> str:
    return name.replace("_fist_bump", "\nfist bump").replace("_", " ")


def _check_columns(data: pd.DataFrame, columns, what: str) -> None:
    missing = [c for c in columns if c not in data.columns]
    if missing:
        raise ValueError(f"{what} needs columns {list(columns)}; missing {missing}, "
                         f"found {list(data.columns)}")



def _rows_with(table: pd.DataFrame, column: str, value) -> pd.DataFrame:
    """The rows of ``table`` whose ``column`` is ``value``; ValueError naming what is there."""
    data = table[table[column] == value]
    if data.empty:
        found = sorted(table[column].unique())
        raise ValueError(f"no rows with {column} {value!r}; found {found}")
    return data

def plot_grouped_bars(table: pd.DataFrame, group: str, metric: str, ax=None,
                      ylabel: str | None = None):
    """Bars of ``mean`` ± ``sd`` per interaction and ``group`` level, min-max as thin lines,
    and an asterisk above bars whose ``significant`` is true."""
    _check_columns(table, ("interaction", group, "metric", "mean", "sd", "min", "max",
                           "significant"), "plot_grouped_bars")
    ax = _axes(ax)
    data = _rows_with(table, "metric", metric)
    interactions = list(dict.fromkeys(data["interaction"]))
    levels = list(dict.fromkeys(data[group]))
    width = 0.8 / len(levels)
    for j, level in enumerate(levels):
        rows = data[data[group] == level].set_index("interaction").reindex(interactions)
        x = np.arange(len(interactions)) + (j - (len(levels) - 1) / 2) * width
        ax.bar(x, rows["mean"], width=width * 0.95, yerr=rows["sd"], capsize=2,
               color=colour(level, j), label=level)
        ax.vlines(x, rows["min"], rows["max"], colors="black", linewidth=0.6)
        for xi, top, sig in zip(x, rows["max"], rows["significant"], strict=True):
            if bool(sig):
                ax.text(xi, top, "*", ha="center", va="bottom", fontsize=12)
    ax.set_xticks(np.arange(len(interactions)), [_tick(i) for i in interactions])
    ax.set_ylabel(ylabel or metric)
    ax.legend(fontsize=8, ncols=min(len(levels), 5), loc="upper left")
    ax.margins(y=0.15)
    return ax


def plot_model_comparison(statistics: pd.DataFrame, metric: str = "mse_position", ax=None):
    """Model comparison: mean ± SD (min-max) MSE per approach and interaction; * p < 0.05."""
    ax = plot_grouped_bars(statistics, "approach", metric, ax=ax,
                           ylabel=f"{metric.replace('_', ' ')} (m² for positions)")
    ax.set_title("Follower prediction error per approach (* p < 0.05 vs hsmm, corrected "
                 "resampled t)")
    return ax


def plot_noise_test(statistics: pd.DataFrame, metric: str = "mse_position", ax=None):
    """HSMM vs HMM with the leader replaced by noise: mean ± SD MSE; * p < 0.05."""
    ax = plot_grouped_bars(statistics, "approach", metric, ax=ax,
                           ylabel=f"{metric.replace('_', ' ')} (m² for positions)")
    ax.set_title("Leader replaced by noise: HSMM vs HMM (* p < 0.05, corrected resampled t)")
    return ax


def plot_classifier_accuracy(accuracy: pd.DataFrame, interaction: str = "overall", ax=None):
    """Accuracy (%) against the observed fraction, one line per classifier (mean over repeats)."""
    _check_columns(accuracy, ("interaction", "classifier", "fraction", "value"),
                   "plot_classifier_accuracy")
    ax = _axes(ax)
    data = accuracy[accuracy["interaction"] == interaction]
    if data.empty:
        raise ValueError(f"no accuracy rows for interaction {interaction!r}")
    for j, (name, block) in enumerate(data.groupby("classifier", sort=False)):
        curve = block.groupby("fraction")["value"].mean()
        ax.plot(curve.index * 100, curve.to_numpy() * 100, marker="o", label=name,
                color=cycle_colour(j))
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel(f"correctly classified, {interaction} (%)")
    ax.set_ylim(0, 102)
    ax.legend()
    return ax


def plot_accuracy_with_ci(table: pd.DataFrame, interaction: str = "overall", ax=None):
    """Accuracy (%) against the observed fraction, one line per classifier (``mean``), with
    its 95 % CI (``ci_low`` .. ``ci_high``) as a band; ``table`` is ``accuracy.csv``."""
    _check_columns(table, ("interaction", "classifier", "fraction", "mean", "ci_low",
                           "ci_high"), "plot_accuracy_with_ci")
    ax = _axes(ax)
    data = _rows_with(table, "interaction", interaction)
    for j, (name, block) in enumerate(data.groupby("classifier", sort=False)):
        block = block.sort_values("fraction")
        x = block["fraction"].to_numpy() * 100
        line_colour = colour(name, j)
        ax.plot(x, block["mean"].to_numpy() * 100, marker="o", label=name, color=line_colour)
        ax.fill_between(x, block["ci_low"].to_numpy() * 100, block["ci_high"].to_numpy() * 100,
                        color=line_colour, alpha=0.2, linewidth=0)
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel(f"correctly classified, {_tick(interaction).replace(chr(10), ' ')} (%)")
    ax.set_ylim(0, 102)
    ax.legend(fontsize=8)
    return ax


def plot_confusion_matrix(confusion: pd.DataFrame, classifier: str, observed_percent: float,
                          ax=None):
    """Confusion matrix of one classifier at one observed part: the share of each true
    interaction's decisions (rows) given to each predicted one (columns), counts written in
    the cells; ``confusion`` is ``confusion.csv``."""
    _check_columns(confusion, ("classifier", "observed_percent", "true", "predicted", "count",
                               "fraction"), "plot_confusion_matrix")
    ax = _axes(ax)
    data = confusion[(confusion["classifier"] == classifier)
                     & np.isclose(confusion["observed_percent"], observed_percent)]
    if data.empty:
        raise ValueError(f"no confusion rows for classifier {classifier!r} at "
                         f"{observed_percent} % observed")
    labels = list(dict.fromkeys([*data["true"], *data["predicted"]]))
    shares = data.pivot_table(index="true", columns="predicted", values="fraction",
                              aggfunc="sum").reindex(index=labels, columns=labels).fillna(0.0)
    counts = data.pivot_table(index="true", columns="predicted", values="count",
                              aggfunc="sum").reindex(index=labels, columns=labels).fillna(0)
    ax.imshow(shares.to_numpy(), vmin=0.0, vmax=1.0, cmap="Blues")
    ticks = np.arange(len(labels))
    ax.set_xticks(ticks, [_tick(n) for n in labels], fontsize=7)
    ax.set_yticks(ticks, [_tick(n) for n in labels], fontsize=7)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.grid(False)
    for (i, j), share in np.ndenumerate(shares.to_numpy()):
        ax.text(j, i, str(int(counts.iat[i, j])), ha="center", va="center", fontsize=7,
                color="white" if share > 0.5 else "black")
    ax.set_title(f"{classifier}, {observed_percent:g} % observed", fontsize=9)
    return ax


def plot_prediction(truth: np.ndarray, predictions: dict[str, np.ndarray], dim=0,
                    rate_hz: float | None = None, ax=None, ylabel: str = "position (m)"):
    """Follower dim(s) ``dim`` (an index or a list) over time: ground truth (dashed) against
    each named prediction."""
    ax = _axes(ax)
    truth = np.asarray(truth)
    dims = [int(dim)] if np.ndim(dim) == 0 else [int(d) for d in dim]
    t = np.arange(len(truth)) / (rate_hz or 1.0)
    for i, d in enumerate(dims):
        ax.plot(t, truth[:, d], color=colour("truth"), linestyle="--",
                label="ground truth" if i == 0 else "_nolegend_")
        for j, (name, pred) in enumerate(predictions.items()):
            ax.plot(t, np.asarray(pred)[:, d], color=colour(name, j),
                    label=name if i == 0 else "_nolegend_")
    ax.set_xlabel("time (s)" if rate_hz else "step")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    return ax


def plot_gaussians(trajectories, means: np.ndarray, covariances: np.ndarray, order=None,
                   dims=(0, 1), labels=("x (m)", "y (m)"), ax=None):
    """Trajectories in two dims with each state's 2-SD ellipse, numbered in ``order``."""
    from matplotlib.patches import Ellipse

    ax = _axes(ax)
    dims = list(dims)
    for seq in trajectories:
        ax.plot(np.asarray(seq)[:, dims[0]], np.asarray(seq)[:, dims[1]], color="#bbbbbb",
                linewidth=0.8)
    order = list(range(len(means))) if order is None else list(order)
    for rank, state in enumerate(order, start=1):
        mean = means[state][dims]
        cov = covariances[state][np.ix_(dims, dims)]
        values, vectors = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1]))
        width, height = 4.0 * np.sqrt(np.maximum(values[::-1], 0.0))
        ax.add_patch(Ellipse(mean, width, height, angle=angle, fill=False, linewidth=1.5,
                             color=cycle_colour(rank)))
        ax.text(mean[0], mean[1], str(rank), ha="center", va="center", fontsize=10,
                fontweight="bold")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_aspect("equal", adjustable="datalim")
    return ax


def plot_transition_matrix(matrix: np.ndarray, order=None, ax=None):
    """The transition matrix as a heat map (states numbered in ``order``)."""
    ax = _axes(ax)
    matrix = np.asarray(matrix)
    order = list(range(len(matrix))) if order is None else list(order)
    shown = matrix[np.ix_(order, order)]
    image = ax.imshow(shown, vmin=0.0, vmax=1.0, cmap="viridis")
    ticks = np.arange(len(order))
    ax.set_xticks(ticks, [str(i + 1) for i in ticks])
    ax.set_yticks(ticks, [str(i + 1) for i in ticks])
    ax.set_xlabel("to state")
    ax.set_ylabel("from state")
    for (i, j), value in np.ndenumerate(shown):
        ax.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=7,
                color="white" if value < 0.5 else "black")
    ax.figure.colorbar(image, ax=ax, fraction=0.046, label="probability")
    return ax


def plot_durations(duration_pmf: np.ndarray, order=None, rate_hz: float | None = None, ax=None):
    """Each state's duration distribution (pmf over frames, or seconds given ``rate_hz``)."""
    ax = _axes(ax)
    pmf = np.asarray(duration_pmf)
    order = list(range(len(pmf))) if order is None else list(order)
    d = np.arange(1, pmf.shape[1] + 1) / (rate_hz or 1.0)
    for rank, state in enumerate(order, start=1):
        ax.plot(d, pmf[state], label=f"state {rank}", color=cycle_colour(rank))
    ax.set_xlabel("duration (s)" if rate_hz else "duration (frames)")
    ax.set_ylabel("probability")
    ax.legend(fontsize=8)
    return ax


def plot_selection_scores(scores: pd.DataFrame, metric: str = "bic", ax=None):
    """A model-selection score against n_states, one line per interaction."""
    _check_columns(scores, ("interaction", "metric", "n_states", "value"), "plot_selection_scores")
    ax = _axes(ax)
    data = _rows_with(scores, "metric", metric)
    for j, (name, block) in enumerate(data.groupby("interaction", sort=False)):
        block = block.sort_values("n_states")
        ax.plot(block["n_states"], block["value"], marker="o", label=name,
                color=cycle_colour(j))
    ax.set_xlabel("number of states")
    ax.set_ylabel(metric.replace("_", " "))
    ax.legend(fontsize=8)
    return ax
