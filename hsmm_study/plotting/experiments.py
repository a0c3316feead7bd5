"""Figures of the experiments: every function is ``plot_*(data, ..., ax=None) -> Axes``.

They draw only; the experiments and the report decide where figures go. Colours, markers,
line styles and hatches come from :mod:`hsmm_study.plotting.style` (one per interaction,
approach, model and classifier in every figure; states from its sequential map); legends
sit outside the data. A significant difference is marked with its direction and size
(:func:`direction_label`), never by a bare asterisk.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hsmm_study.plotting import style
from hsmm_study.plotting.style import colour, legend_outside, series_style, state_colours


def _axes(ax, figsize=(style.MAX_FIGURE_WIDTH, 4.0)):
    if ax is None:
        ax = style.new_figure(figsize=figsize)[1][0, 0]
    return ax


def direction_label(approach: str, better: str, relative_diff: float,
                    significant: bool) -> str:
    """The mark of one approach's paired test against the reference: its relative difference
    and whether it is significantly ``better`` or ``worse`` (``"-12 % better"``); ``""``
    when the difference is not significant."""
    if not bool(significant) or str(better) in ("", "none", "nan"):
        return ""
    word = "better" if str(better) == str(approach) else "worse"
    if not np.isfinite(float(relative_diff)):
        return word
    return f"{100.0 * float(relative_diff):+.0f} % {word}".replace("-", "−")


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
    """Bars of ``mean`` ± ``sd`` per interaction and ``group`` level, min-max as thin lines;
    above a bar whose ``significant`` is true its :func:`direction_label` (from ``better``
    and ``relative_diff`` when the table has them, else ``"significant"``)."""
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
               color=colour(level, j), hatch=style.hatch(level), edgecolor="white",
               linewidth=0.0, label=str(level))
        ax.vlines(x, rows["min"], rows["max"], colors="black", linewidth=0.6)
        better = rows["better"] if "better" in rows else pd.Series("", index=rows.index)
        relative = (rows["relative_diff"] if "relative_diff" in rows
                    else pd.Series(np.nan, index=rows.index))
        tops = np.fmax(rows["max"].to_numpy(float), (rows["mean"] + rows["sd"]).to_numpy(float))
        for xi, top, sig, wins, rel in zip(x, tops, rows["significant"], better,
                                           relative, strict=True):
            mark = (direction_label(level, wins, rel, sig) if "better" in rows
                    else ("significant" if bool(sig) else ""))
            if mark:
                ax.text(xi, top, " " + mark, ha="center", va="bottom", rotation=90,
                        fontsize=style.MIN_FONT_PT)
    ax.set_xticks(np.arange(len(interactions)), [_tick(i) for i in interactions])
    ax.set_ylabel(ylabel or style.label(metric))
    legend_outside(ax)
    ax.margins(y=0.35)
    return ax


def mse_label(metric: str, unit: str) -> str:
    """The axis label of an MSE metric: ``mse_position`` in ``unit``² (the follower's unit),
    ``mse_all`` over dims of mixed units."""
    if metric == "mse_position":
        return "follower position MSE" + style.unit_suffix(unit, 2)
    if metric == "mse_all":
        return "follower MSE, all dims (mixed units)"
    return style.label(metric)


def plot_model_comparison(statistics: pd.DataFrame, metric: str = "mse_position", ax=None,
                          unit: str = "m"):
    """Model comparison: mean ± SD (min-max) MSE per approach and interaction, marked where
    an approach is significantly better or worse than the HSMM (``unit``: the follower's)."""
    ax = plot_grouped_bars(statistics, "approach", metric, ax=ax, ylabel=mse_label(metric, unit))
    ax.set_title("Follower prediction error per approach (vs hsmm, corrected resampled t)")
    return ax


def plot_noise_test(statistics: pd.DataFrame, metric: str = "mse_position", ax=None,
                    unit: str = "m"):
    """HSMM vs HMM with the leader replaced by noise: mean ± SD MSE, marked where the HMM
    is significantly better or worse than the HSMM."""
    ax = plot_grouped_bars(statistics, "approach", metric, ax=ax, ylabel=mse_label(metric, unit))
    ax.set_title("Leader replaced by noise: HMM vs HSMM (corrected resampled t)")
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
        ax.plot(curve.index * 100, curve.to_numpy() * 100, **series_style(name, j))
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel(f"correctly classified, {style.label(interaction)} (%)")
    ax.set_ylim(0, 102)
    legend_outside(ax)
    return ax


def plot_accuracy_with_ci(table: pd.DataFrame, interaction: str = "overall", ax=None,
                          legend: bool = True):
    """Accuracy (%) against the observed fraction, one line per classifier (``mean``), with
    its 95 % CI (``ci_low`` .. ``ci_high``) as a band; ``table`` is ``accuracy.csv``."""
    _check_columns(table, ("interaction", "classifier", "fraction", "mean", "ci_low",
                           "ci_high"), "plot_accuracy_with_ci")
    ax = _axes(ax)
    data = _rows_with(table, "interaction", interaction)
    for j, (name, block) in enumerate(data.groupby("classifier", sort=False)):
        block = block.sort_values("fraction")
        x = block["fraction"].to_numpy() * 100
        line = series_style(name, j)
        ax.plot(x, block["mean"].to_numpy() * 100, **line)
        ax.fill_between(x, block["ci_low"].to_numpy() * 100, block["ci_high"].to_numpy() * 100,
                        color=line["color"], alpha=0.2, linewidth=0)
    ax.set_xlabel("observed part of the leader's motion (%)")
    ax.set_ylabel(f"correctly classified, {style.label(interaction)} (%)")
    ax.set_ylim(0, 102)
    if legend:
        legend_outside(ax)
    return ax


def plot_confusion_matrix(confusion: pd.DataFrame, classifier: str, observed_percent: float,
                          ax=None, x_labels: bool = True, y_labels: bool = True):
    """Confusion matrix of one classifier at one observed part: the share of each true
    interaction's decisions (rows) given to each predicted one (columns), counts written in
    the cells; ``confusion`` is ``confusion.csv``. ``x_labels``/``y_labels`` False: that
    axis has no ticks nor labels (an inner panel of a grid whose outer panels name them)."""
    _check_columns(confusion, ("classifier", "observed_percent", "true", "predicted", "count",
                               "fraction"), "plot_confusion_matrix")
    ax = _axes(ax)
    data = confusion[(confusion["classifier"] == classifier)
                     & np.isclose(confusion["observed_percent"], observed_percent)]
    if data.empty:
        raise ValueError(f"no confusion rows for classifier {classifier!r} at "
                         f"{observed_percent} % observed")
    labels = list(dict.fromkeys([*data["true"], *data["predicted"]]))
    position = {name: i for i, name in enumerate(labels)}
    shares = np.zeros((len(labels), len(labels)))  # summed per cell, as in a pivot table
    counts = np.zeros((len(labels), len(labels)), dtype=int)
    for true, predicted, share, count in zip(data["true"], data["predicted"], data["fraction"],
                                             data["count"], strict=True):
        cell = position[true], position[predicted]
        shares[cell] += 0.0 if np.isnan(share) else share
        counts[cell] += int(count)
    ax.imshow(shares, vmin=0.0, vmax=1.0, cmap="Blues")
    ticks = np.arange(len(labels))
    names = [_tick(n) for n in labels]
    ax.set_xticks(ticks if x_labels else [], names if x_labels else [])
    ax.set_yticks(ticks if y_labels else [], names if y_labels else [])
    ax.set_xlabel("predicted" if x_labels else "")
    ax.set_ylabel("true" if y_labels else "")
    ax.grid(False)
    for (i, j), share in np.ndenumerate(shares):  # inside their cells: not for the layout
        ax.text(j, i, str(counts[i, j]), ha="center", va="center", in_layout=False,
                fontsize=style.MIN_FONT_PT, color="white" if share > 0.5 else "black")
    # y given: no automatic placement, which would only move the title above top ticks or
    # an offset text (an image has neither) and costs a third of drawing the panel
    ax.set_title(f"{style.label(classifier)}, {observed_percent:g} % observed",
                 fontsize=style.MIN_FONT_PT, y=1.0)
    return ax


#: Line widths that tell the follower dims of one prediction plot apart (with their names).
DIM_WIDTHS = (1.8, 1.2, 0.7)


def plot_prediction(truth: np.ndarray, predictions: dict[str, np.ndarray], dim=0,
                    rate_hz: float | None = None, ax=None, ylabel: str = "position (m)",
                    dim_names=None):
    """Follower dim(s) ``dim`` (an index or a list) over time: ground truth (black, dashed)
    against each named prediction (its colour); each dim is named at its line's end
    (``dim_names``, default ``dim 0``, ...) and drawn with its own width."""
    ax = _axes(ax)
    truth = np.asarray(truth)
    dims = [int(dim)] if np.ndim(dim) == 0 else [int(d) for d in dim]
    names = list(dim_names) if dim_names is not None else [f"dim {d}" for d in dims]
    if len(names) != len(dims):
        raise ValueError(f"{len(names)} dim_names for {len(dims)} dims {dims}")
    t = np.arange(len(truth)) / (rate_hz or 1.0)
    for i, d in enumerate(dims):
        width = DIM_WIDTHS[i % len(DIM_WIDTHS)]
        ax.plot(t, truth[:, d], color=colour("truth"), linestyle="--", linewidth=width,
                label="ground truth" if i == 0 else "_nolegend_")
        for j, (name, pred) in enumerate(predictions.items()):
            ax.plot(t, np.asarray(pred)[:, d], color=colour(name, j), linewidth=width,
                    label=str(name) if i == 0 else "_nolegend_")
        ax.annotate(names[i], (t[-1], truth[-1, d]), xytext=(4, 0),
                    textcoords="offset points", va="center", fontsize=style.MIN_FONT_PT)
    ax.set_xlabel("time (s)" if rate_hz else "step")
    ax.set_ylabel(ylabel)
    ax.margins(x=0.08)
    legend_outside(ax)
    return ax


def plot_gaussians(trajectories, means: np.ndarray, covariances: np.ndarray, order=None,
                   dims=(0, 1), labels=("x (m)", "y (m)"), ax=None):
    """Trajectories in two dims with each state's 2-SD ellipse, numbered in ``order``."""
    from matplotlib.patches import Ellipse

    ax = _axes(ax)
    dims = list(dims)
    order = list(range(len(means))) if order is None else list(order)
    colours = state_colours(len(order))
    for seq in trajectories:
        ax.plot(np.asarray(seq)[:, dims[0]], np.asarray(seq)[:, dims[1]], color="#bbbbbb",
                linewidth=0.8)
    for rank, state in enumerate(order, start=1):
        mean = means[state][dims]
        cov = covariances[state][np.ix_(dims, dims)]
        values, vectors = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1]))
        width, height = 4.0 * np.sqrt(np.maximum(values[::-1], 0.0))
        ax.add_patch(Ellipse(mean, width, height, angle=angle, fill=False, linewidth=1.5,
                             color=colours[rank - 1]))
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
    ax.grid(False)
    ticks = np.arange(len(order))
    ax.set_xticks(ticks, [str(i + 1) for i in ticks])
    ax.set_yticks(ticks, [str(i + 1) for i in ticks])
    ax.set_xlabel("to state")
    ax.set_ylabel("from state")
    for (i, j), value in np.ndenumerate(shown):
        if value >= 0.005:  # an empty cell stays blank
            ax.text(j, i, f"{value:.2f}".removeprefix("0"), ha="center", va="center",
                    fontsize=style.MIN_FONT_PT, color="white" if value < 0.5 else "black")
    ax.figure.colorbar(image, ax=ax, fraction=0.046, label="probability")
    return ax


def plot_durations(duration_pmf: np.ndarray, order=None, rate_hz: float | None = None, ax=None):
    """Each state's duration distribution (pmf over frames, or seconds given ``rate_hz``)."""
    ax = _axes(ax)
    pmf = np.asarray(duration_pmf)
    order = list(range(len(pmf))) if order is None else list(order)
    d = np.arange(1, pmf.shape[1] + 1) / (rate_hz or 1.0)
    colours = state_colours(len(order))
    for rank, state in enumerate(order, start=1):
        ax.plot(d, pmf[state], label=f"state {rank}", color=colours[rank - 1])
    ax.set_xlabel("duration (s)" if rate_hz else "duration (frames)")
    ax.set_ylabel("probability")
    legend_outside(ax, ncols=2 if len(order) > 6 else 1)
    return ax


def plot_selection_scores(scores: pd.DataFrame, metric: str = "bic", ax=None):
    """A model-selection score against n_states, one line per interaction."""
    _check_columns(scores, ("interaction", "metric", "n_states", "value"), "plot_selection_scores")
    ax = _axes(ax)
    data = _rows_with(scores, "metric", metric)
    for j, (name, block) in enumerate(data.groupby("interaction", sort=False)):
        block = block.sort_values("n_states")
        ax.plot(block["n_states"], block["value"], **series_style(name, j))
    ax.set_xlabel("number of states")
    ax.set_ylabel(SCORE_LABELS.get(metric, style.label(metric)))
    legend_outside(ax)
    return ax


#: Axis labels of the model-selection scores (log-likelihoods are in nats).
SCORE_LABELS = {"bic": "BIC (lower is better)",
                "heldout_log_likelihood": "held-out log-likelihood (nats)",
                "log_likelihood": "training log-likelihood (nats)"}
