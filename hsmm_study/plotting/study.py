"""User-study figures: item means with SD bars and significance marks (with the direction
and Cohen's d_z), would-repeat counts, Likert stacked bars. Each ``plot_*`` draws on ``ax`` (a
new figure when None) and returns it; colours come from :mod:`hsmm_study.plotting.style`."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from hsmm_study.plotting import style
from hsmm_study.plotting.style import colour, legend_outside, new_figure


def _axes(ax: Axes | None, size: tuple[float, float]) -> Axes:
    if ax is None:
        _, axes = new_figure(figsize=(min(size[0], style.MAX_FIGURE_WIDTH), size[1]))
        ax = axes[0, 0]
    return ax


def significance_mark(p: float, alpha: float = 0.05) -> str:
    """``"*"`` for p < alpha, ``"**"`` for p < alpha / 5, ``"***"`` for p < alpha / 50."""
    if not np.isfinite(p) or p >= alpha:
        return ""
    return "***" if p < alpha / 50 else "**" if p < alpha / 5 else "*"


def pair_mark(row, p_column: str = "p_corr", alpha: float = 0.05, sep: str = ", ") -> str:
    """The label of one significant pair: its asterisks, which condition rated higher and
    Cohen's d_z (``"*, hsmm higher, d=0.80"``; ``sep`` between the parts); ``""`` when not
    significant."""
    mark = significance_mark(getattr(row, p_column), alpha)
    if not mark:
        return ""
    diff = float(getattr(row, "mean_diff", np.nan))
    higher = row.A if diff > 0 else row.B
    d = getattr(row, "cohen_dz", np.nan)
    if not np.isfinite(diff):
        return mark
    parts = [mark, f"{higher} higher"]
    if d is not None and np.isfinite(float(d)):
        parts.append(f"d={abs(float(d)):.2f}")
    return sep.join(parts)


def plot_item_means(descriptives: pd.DataFrame, pairwise: pd.DataFrame | None = None, *,
                    conditions: Sequence[str] | None = None, p_column: str = "p_corr",
                    alpha: float = 0.05, scale: tuple[int, int] | None = None,
                    ax: Axes | None = None) -> Axes:
    """Grouped bars of the mean per item and condition with ±SD error bars.

    ``descriptives`` is the table of ``statistics.descriptives``; ``pairwise`` (that of
    ``statistics.pairwise_ttests``) adds a bracket over every pair whose ``p_column`` is
    below ``alpha``, labelled by :func:`pair_mark` (which condition is higher, d_z).
    """
    items = list(dict.fromkeys(descriptives["item"]))
    conditions = list(conditions) if conditions is not None else \
        list(dict.fromkeys(descriptives["condition"]))
    ax = _axes(ax, (style.MAX_FIGURE_WIDTH, 4.0))
    width = 0.8 / len(conditions)
    x = np.arange(len(items))
    table = descriptives.set_index(["item", "condition"])
    tops = np.zeros(len(items))
    for k, cond in enumerate(conditions):
        means = np.array([table.at[(i, cond), "mean"] for i in items], dtype=float)
        sds = np.nan_to_num(np.array([table.at[(i, cond), "SD"] for i in items], dtype=float))
        ax.bar(x + (k - (len(conditions) - 1) / 2) * width, means, width, yerr=sds, capsize=3,
               label=str(cond), color=colour(cond, k), hatch=style.hatch(cond),
               edgecolor="white", linewidth=0.0)
        tops = np.maximum(tops, means + sds)
    step = 0.06 * (scale[1] - scale[0]) if scale else 0.3
    if pairwise is not None:
        for row in pairwise.itertuples(index=False):
            mark = pair_mark(row, p_column, alpha, sep="\n")
            if not mark or row.item not in items:
                continue
            i = items.index(row.item)
            xa = x[i] + (conditions.index(row.A) - (len(conditions) - 1) / 2) * width
            xb = x[i] + (conditions.index(row.B) - (len(conditions) - 1) / 2) * width
            y = tops[i] + step / 2
            ax.plot([xa, xa, xb, xb], [y, y + step / 3, y + step / 3, y], color="black", lw=1)
            ax.text((xa + xb) / 2, y + step / 3, mark, ha="center", va="bottom",
                    fontsize=style.MIN_FONT_PT, linespacing=1.0)
            tops[i] = y + step * (1 + 1.6 * mark.count("\n"))
    ax.set_xticks(x, items, rotation=30, ha="right")
    ax.set_ylabel("mean rating (± SD)")
    if scale is not None:
        ax.set_ylim(scale[0] - 0.5 if scale[0] > 0 else 0, max(scale[1], tops.max()) + step)
    legend_outside(ax, title="condition")
    return ax


def plot_would_repeat(counts: pd.DataFrame, *, ax: Axes | None = None) -> Axes:
    """Stacked yes/no bars per condition from ``statistics.would_repeat_counts``."""
    ax = _axes(ax, (4.0, 4.0))
    x = np.arange(len(counts))
    ax.bar(x, counts["n_yes"], label="yes", color=style.OKABE_ITO["bluish_green"])
    ax.bar(x, counts["n_no"], bottom=counts["n_yes"], label="no", color=style.GREY,
           hatch="//", edgecolor="white", linewidth=0.0)
    for k, row in enumerate(counts.itertuples(index=False)):
        ax.text(k, row.n_yes / 2, f"{row.n_yes}/{row.n}", ha="center", va="center")
    ax.set_xticks(x, [style.label(c) for c in counts["condition"]])
    ax.set_ylabel("answers: would repeat (count)")
    ax.set_ylim(0, max(int(counts["n"].max()), 1))
    legend_outside(ax)
    return ax


def plot_likert_stacked(ratings: pd.DataFrame, scale_min: int, scale_max: int, *,
                        conditions: Sequence[str] | None = None,
                        ax: Axes | None = None) -> Axes:
    """Horizontal stacked bars of the share of each scale point per item and condition
    (from the trial-level ratings)."""
    items = list(dict.fromkeys(ratings["item"]))
    conditions = list(conditions) if conditions is not None else \
        list(dict.fromkeys(ratings["condition"]))
    rows = [(i, c) for i in items for c in conditions]
    ax = _axes(ax, (7.0, 0.35 * len(rows) + 1.5))
    points = np.arange(scale_min, scale_max + 1)
    shares = np.array([[np.mean(ratings.loc[(ratings["item"] == i) & (ratings["condition"] == c),
                                            "rating"] == v) for v in points] for i, c in rows])
    colours = matplotlib.colormaps[style.RATING_COLORMAP](np.linspace(0.05, 0.95, len(points)))
    left = np.zeros(len(rows))
    y = np.arange(len(rows))
    for k, value in enumerate(points):
        ax.barh(y, shares[:, k], left=left, color=colours[k], label=str(value))
        left += shares[:, k]
    ax.set_yticks(y, [f"{i} / {c}" for i, c in rows])
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of ratings")
    ax.legend(title="rating", ncols=len(points), loc="lower center", bbox_to_anchor=(0.5, 1.0),
              fontsize=style.MIN_FONT_PT, frameon=False)
    return ax
