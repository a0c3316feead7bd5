"""Shared figure style: one colour per approach, model, controller, classifier and condition.

Every figure of the package takes its colours from :data:`COLOURS` through :func:`colour`,
so the same approach has the same colour in every figure of the package. :func:`new_figure`
makes a figure in the one style (fonts, grid) and :func:`save_figure` writes it as PNG and
PDF, both atomically; :func:`png_as_pdf` wraps a raster image in a PDF page.
"""

from __future__ import annotations

import io
from pathlib import Path

from hsmm_study.results import atomic_write_bytes

#: Name -> colour. HSMM-based methods are green, HMMs orange, the mean-trajectory baseline
#: and the hard-coded controller grey/brown.
COLOURS = {
    # model-comparison approaches and model kinds
    "hsmm": "#1b9e77",
    "position_only": "#7570b3",
    "single_model": "#e7298a",
    "hmm": "#d95f02",
    "mean_trajectory": "#999999",
    # Pepper controllers and user-study conditions
    "hsmm_ik": "#e6ab02",
    "hard_coded": "#a6761d",
    # classifiers
    "majority_vote": "#1f78b4",
    "log_likelihood": "#e31a1c",
    # interactions (lines per interaction)
    "hand_wave": "#4477aa",
    "handshake": "#ee6677",
    "rocket_fist_bump": "#228833",
    "parachute_fist_bump": "#aa3377",
    # ground truth and the paper's own numbers
    "truth": "#000000",
    "paper": "#000000",
}
#: Colours for names not in :data:`COLOURS`, cycled by index.
FALLBACK_COLOURS = ("#66ccee", "#ccbb44", "#bbbbbb", "#666666", "#b15928", "#6a3d9a")
#: Font sizes and grid used by every report figure.
RC_PARAMS = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}
FIGURE_FORMATS = ("png", "pdf")
DPI = 130


def cycle_colour(index: int) -> str:
    """The ``index``-th colour of :data:`FALLBACK_COLOURS` (states, unnamed series)."""
    return FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)]


def colour(name: str, index: int = 0) -> str:
    """The colour of ``name`` (approach, model, controller, classifier, condition).

    Names not in :data:`COLOURS` get ``FALLBACK_COLOURS[index % 6]``.
    """
    if not isinstance(name, str):
        raise TypeError(f"colour expects a name (str), found {type(name).__name__}")
    return COLOURS.get(name, cycle_colour(index))


def label(name: str) -> str:
    """A readable legend label: ``rocket_fist_bump`` -> ``rocket fist bump``."""
    return str(name).replace("_", " ")


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(7.0, 4.0), **kwargs):
    """A pyplot-free Figure in the report style and its axes array (always 2-D)."""
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(RC_PARAMS):
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


def figure_metadata(fmt: str) -> dict | None:
    """Metadata for ``savefig`` that keeps a figure file byte-identical between runs (a
    PDF otherwise records its creation time)."""
    return {"CreationDate": None} if fmt == "pdf" else None


def save_figure(fig, stem: Path, formats=FIGURE_FORMATS) -> list[Path]:
    """Write ``fig`` to ``stem.png`` and ``stem.pdf`` (atomically); returns the paths."""
    import matplotlib

    stem = Path(stem)
    written = []
    with matplotlib.rc_context(RC_PARAMS):
        for fmt in formats:
            buffer = io.BytesIO()
            fig.savefig(buffer, format=fmt, dpi=DPI, metadata=figure_metadata(fmt))
            written.append(atomic_write_bytes(stem.with_suffix(f".{fmt}"), buffer.getvalue()))
    return written


def png_as_pdf(png: bytes, dpi: float = 110.0) -> bytes:
    """A one-page PDF holding the raster image ``png`` at its pixel size / ``dpi``."""
    import io

    from matplotlib.figure import Figure as MplFigure
    from matplotlib.image import imread

    image = imread(io.BytesIO(png), format="png")
    height, width = image.shape[:2]
    fig = MplFigure(figsize=(width / dpi, height / dpi))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.imshow(image)
    ax.set_axis_off()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="pdf", dpi=dpi, metadata=figure_metadata("pdf"))
    return buffer.getvalue()
