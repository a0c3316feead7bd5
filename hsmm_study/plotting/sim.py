"""Figures of the simulated Pepper trials: a strip of rendered frames, hand distance over time,
metrics and reach feasibility against the placement."""

from __future__ import annotations

import matplotlib.patches
import numpy as np
import pandas as pd

from hsmm_study.plotting import style
from hsmm_study.plotting.style import legend_outside, new_figure, series_style


def _axes(ax):
    if ax is not None:
        return ax
    return new_figure(figsize=(style.MAX_FIGURE_WIDTH, 3))[1][0, 0]


def plot_frame_strip(images, times=None, ax=None, title: str | None = None, gap: int = 4):
    """The rendered frames (each (H, W, 3) uint8) side by side, labelled with their times (s)."""
    images = [np.asarray(image) for image in images]
    if not images:
        raise ValueError("plot_frame_strip needs at least one image, found none")
    shape = images[0].shape
    if len(shape) != 3 or shape[2] != 3 or any(image.shape != shape for image in images):
        raise ValueError(
            f"images must share one (H, W, 3) shape, found {[image.shape for image in images]}"
        )
    if times is not None and len(times) != len(images):
        raise ValueError(f"{len(times)} times for {len(images)} images")
    height, width, _ = shape
    spacer = np.full((height, gap, 3), 255, dtype=np.uint8)
    pieces = []
    for i, image in enumerate(images):
        pieces.append(image.astype(np.uint8))
        if i < len(images) - 1:
            pieces.append(spacer)
    ax = _axes(ax)
    ax.imshow(np.hstack(pieces))
    ax.set_axis_off()
    if times is not None:
        for i, t in enumerate(times):
            if not np.isfinite(t):
                continue  # a blank frame filling the row
            ax.text(
                i * (width + gap) + width / 2,
                height - 6,
                f"t = {t:.1f} s",
                ha="center",
                va="bottom",
                fontsize=style.MIN_FONT_PT,
                bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0},
            )
    if title:
        ax.set_title(title)
    return ax


def plot_hand_distance(
    data: pd.DataFrame,
    ax=None,
    contact_span=None,
    contact_distance: float | None = None,
    title: str | None = None,
    legend: bool = True,
):
    """Hand-to-hand distance over time, one line per controller.

    ``data`` has columns ``controller, time, distance`` (s, m); ``contact_span`` (start, stop)
    shades the human's contact phase; ``contact_distance`` draws the contact threshold.
    """
    missing = {"controller", "time", "distance"} - set(data.columns)
    if missing:
        raise ValueError(
            "plot_hand_distance needs columns controller, time, distance; "
            f"missing {sorted(missing)}"
        )
    if data.empty:
        raise ValueError("plot_hand_distance got an empty table")
    ax = _axes(ax)
    if contact_span is not None:
        ax.axvspan(*contact_span, color="0.9", label="human contact phase")
    for k, (controller, part) in enumerate(data.groupby("controller", sort=False)):
        line = {**series_style(str(controller), k), "marker": ""}
        ax.plot(part["time"], part["distance"], **line)
    if contact_distance is not None:
        ax.axhline(contact_distance, color="0.4", linestyle=(0, (1, 3)),
                   label="contact threshold")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("hand-to-hand distance (m)")
    ax.set_ylim(bottom=0.0)
    if legend:
        legend_outside(ax)
    if title:
        ax.set_title(title)
    return ax


def metric_label(metric: str, unit: str = "") -> str:
    """The axis label of a trial metric with its unit (``"1"``: a share or unitless)."""
    name = style.label(metric)
    if unit == "1":
        return f"{name} (unitless)"
    return name + style.unit_suffix(unit)


def plot_metric_by_placement(results: pd.DataFrame, metric: str, ax=None,
                             title: str | None = None, legend: bool = True, unit: str = ""):
    """Mean (± standard error over test demonstrations) of ``metric`` against the human's
    height offset, one line per controller, from tidy trial results (``height_offset``,
    ``controller``, ``demo``, ``metric``, ``value``); ``unit`` labels the y axis."""
    missing = {"height_offset", "controller", "metric", "value"} - set(results.columns)
    if missing:
        raise ValueError(f"plot_metric_by_placement needs columns {sorted(missing)}")
    part = results[results["metric"] == metric]
    if part.empty:
        raise ValueError(f"no rows of metric {metric!r} to plot")
    ax = _axes(ax)
    for k, (controller, rows) in enumerate(part.groupby("controller", sort=False)):
        stats = rows.groupby("height_offset")["value"].agg(["mean", "std", "count"])
        se = stats["std"].fillna(0.0) / np.sqrt(stats["count"])
        ax.errorbar(stats.index, stats["mean"], yerr=se, capsize=3,
                    **series_style(str(controller), k))
    ax.set_xlabel("human height offset (m; 0: natural)")
    ax.set_ylabel(metric_label(metric, unit))
    if title:
        ax.set_title(title)
    if legend:
        legend_outside(ax)
    return ax


def plot_reach_feasibility(table: pd.DataFrame, ax=None, title: str | None = None):
    """Reach feasibility (fraction of contact-phase frames Pepper can reach) per placement as
    a grid: human height offset (rows) x human distance (columns), each cell labelled in
    percent; the main condition (``main`` True, when the column exists) is outlined."""
    missing = {"height_offset", "human_distance", "reach_feasibility"} - set(table.columns)
    if missing:
        raise ValueError(f"plot_reach_feasibility needs columns {sorted(missing)}")
    if table.empty:
        raise ValueError("plot_reach_feasibility got an empty table")
    grid = table.pivot_table(index="height_offset", columns="human_distance",
                             values="reach_feasibility", aggfunc="mean")
    grid = grid.sort_index(ascending=False)
    ax = _axes(ax)
    image = ax.imshow(grid.to_numpy(), vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            value = grid.iat[i, j]
            if np.isfinite(value):
                ax.text(j, i, f"{100 * value:.0f} %", ha="center", va="center",
                        fontsize=style.MIN_FONT_PT,
                        color="white" if value < 0.6 else "black")
    if "main" in table:
        for _, row in table[table["main"].astype(bool)].iterrows():
            i = list(grid.index).index(row["height_offset"])
            j = list(grid.columns).index(row["human_distance"])
            ax.add_patch(matplotlib.patches.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                                      edgecolor=style.OKABE_ITO["vermillion"],
                                                      linewidth=2))
    ax.set_xticks(range(grid.shape[1]), [f"{d:g}" for d in grid.columns])
    ax.set_yticks(range(grid.shape[0]), [f"{h:+g}" for h in grid.index])
    ax.set_xlabel("human distance (m)")
    ax.set_ylabel("human height offset (m)")
    ax.figure.colorbar(image, ax=ax, label="reachable fraction")
    ax.set_title(title or "contact-phase frames Pepper can reach (outlined: main)")
    return ax
