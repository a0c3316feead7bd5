"""The one figure style: palette, markers, fonts, sizes, legends and the SIMULATED label.

Every figure of the package takes its colours from :data:`COLOURS` through :func:`colour`
and its second channel (marker, line style, hatch) from :func:`marker`, :func:`linestyle`
and :func:`hatch`, so an interaction, a controller, a model or an approach looks the same in
every figure. The colours are the Okabe-Ito set (colour-blind safe); states are coloured
from one sequential map (:func:`state_colours`, no repeats). Figures are drawn for the
width they are shown at: at most :data:`MAX_FIGURE_WIDTH` inches with text of at least
:data:`MIN_FONT_PT`, which :func:`smallest_shown_text` checks against the report's text
column. :func:`new_figure` makes a figure in this style and :func:`save_figure` writes it as
PNG and PDF, both atomically and with the cyclic garbage collector paused
(:func:`paused_gc`); :func:`png_as_pdf` wraps a raster image in a PDF page.
"""

from __future__ import annotations

import gc
import io
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

from hsmm_study.results import atomic_write_bytes

#: The Okabe-Ito colours (Okabe & Ito 2008), safe for the common colour-vision deficiencies.
OKABE_ITO = {
    "black": "#000000",
    "orange": "#e69f00",
    "sky_blue": "#56b4e9",
    "bluish_green": "#009e73",
    "yellow": "#f0e442",
    "blue": "#0072b2",
    "vermillion": "#d55e00",
    "reddish_purple": "#cc79a7",
}
GREY = "#999999"
_C = OKABE_ITO

#: Interaction -> colour (fixed in every figure).
INTERACTION_COLOURS = {
    "hand_wave": _C["sky_blue"],
    "handshake": _C["orange"],
    "rocket_fist_bump": _C["reddish_purple"],
    "parachute_fist_bump": _C["blue"],
}
#: Follower-prediction approach / model kind -> colour (the HSMM green, the HMM vermillion).
APPROACH_COLOURS = {
    "hsmm": _C["bluish_green"],
    "position_only": _C["blue"],
    "single_model": _C["reddish_purple"],
    "hmm": _C["vermillion"],
    "mean_trajectory": GREY,
}
#: Pepper controller and user-study condition -> colour (``hsmm`` as the approach).
CONTROLLER_COLOURS = {
    "hsmm": APPROACH_COLOURS["hsmm"],
    "hsmm_ik": _C["blue"],
    "hard_coded": _C["orange"],
}
#: Classifier -> colour.
CLASSIFIER_COLOURS = {
    "majority_vote": _C["blue"],
    "log_likelihood": _C["vermillion"],
}
#: Reference lines: the recorded ground truth and the paper's own numbers.
REFERENCE_COLOURS = {"truth": _C["black"], "paper": _C["black"]}

#: Name -> colour, every family in one map (a name has one colour in every figure).
COLOURS = {**INTERACTION_COLOURS, **APPROACH_COLOURS, **CONTROLLER_COLOURS,
           **CLASSIFIER_COLOURS, **REFERENCE_COLOURS}
#: Colours for names not in :data:`COLOURS`, cycled by index (Okabe-Ito without black).
FALLBACK_COLOURS = tuple(v for k, v in OKABE_ITO.items() if k != "black")

#: Name -> marker (the second channel of lines and points).
MARKERS = {
    "hand_wave": "o", "handshake": "s", "rocket_fist_bump": "^", "parachute_fist_bump": "D",
    "hsmm": "o", "position_only": "s", "single_model": "^", "hmm": "D",
    "mean_trajectory": "v", "hsmm_ik": "s", "hard_coded": "^",
    "majority_vote": "o", "log_likelihood": "s", "paper": "x", "truth": "",
}
FALLBACK_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: Name -> line style (solid for the package's own lines).
LINESTYLES = {"hsmm_ik": "--", "hard_coded": ":", "hmm": "--", "position_only": "-.",
              "single_model": (0, (3, 1, 1, 1)), "mean_trajectory": ":", "truth": "--",
              "paper": "--", "log_likelihood": "--"}
#: Name -> bar hatch (the second channel of bars).
HATCHES = {"hsmm": "", "position_only": "//", "single_model": "..", "hmm": "\\\\",
           "mean_trajectory": "xx", "hsmm_ik": "//", "hard_coded": ".."}
#: The sequential map states are coloured from (one colour per state, no repeats).
STATE_COLORMAP = "viridis"
#: The diverging map of rating scales (low to high; purple-orange, colour-blind safe).
RATING_COLORMAP = "PuOr"

#: Smallest font (pt) at a figure's own size; every font of the style is at least this.
MIN_FONT_PT = 9.0
#: Widest figure (inches): a figure this wide with :data:`MIN_FONT_PT` text still shows that
#: text at 9 pt in a 768 px column (the report's text column at an 800 px window).
MAX_FIGURE_WIDTH = 8.0
#: The report's HTML text column (CSS px) at a 1280 px window; an image narrower than it
#: is shown at its pixel size, a wider one scaled down to it.
COLUMN_PX = 992
#: CSS pixels per inch (and points per inch) of a browser.
CSS_PX_PER_INCH = 96.0
POINTS_PER_INCH = 72.0
#: Font sizes and grid used by every report figure.
RC_PARAMS = {
    "font.size": MIN_FONT_PT,
    "axes.titlesize": 10,
    "axes.labelsize": MIN_FONT_PT,
    "xtick.labelsize": MIN_FONT_PT,
    "ytick.labelsize": MIN_FONT_PT,
    "legend.fontsize": MIN_FONT_PT,
    "legend.title_fontsize": MIN_FONT_PT,
    "figure.titlesize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}
FIGURE_FORMATS = ("png", "pdf")
DPI = 130
#: The label of every figure drawn from simulated data (Pepper trials, the example study).
SIMULATED_LABEL = "SIMULATED"


@contextmanager
def paused_gc() -> Iterator[None]:
    """Python's cyclic garbage collector paused inside the block (as it was after it).

    For work that allocates many objects and frees them by reference counting, such as
    importing a large module or drawing a figure that stays in use: a full collection in
    the middle of it scans every object of the process (about 0.1 s CPU each in an
    experiment run, with numba, pandas and Hydra loaded) and finds nothing to free.
    Garbage made inside the block is collected later, as usual.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def cycle_colour(index: int) -> str:
    """The ``index``-th colour of :data:`FALLBACK_COLOURS` (unnamed series)."""
    return FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)]


def colour(name: str, index: int = 0) -> str:
    """The colour of ``name`` (interaction, approach, model, controller, classifier,
    condition); a name not in :data:`COLOURS` gets ``cycle_colour(index)``."""
    if not isinstance(name, str):
        raise TypeError(f"colour expects a name (str), found {type(name).__name__}")
    return COLOURS.get(name, cycle_colour(index))


def marker(name: str, index: int = 0) -> str:
    """The marker of ``name`` (:data:`MARKERS`, else cycled by ``index``)."""
    return MARKERS.get(str(name), FALLBACK_MARKERS[index % len(FALLBACK_MARKERS)])


def linestyle(name: str):
    """The line style of ``name`` (:data:`LINESTYLES`, else solid)."""
    return LINESTYLES.get(str(name), "-")


def hatch(name: str) -> str:
    """The bar hatch of ``name`` (:data:`HATCHES`, else none)."""
    return HATCHES.get(str(name), "")


def series_style(name: str, index: int = 0) -> dict:
    """Keyword arguments of ``Axes.plot`` / ``errorbar`` for the series ``name``: its
    colour, marker and line style, and its name as the label (as the tables spell it)."""
    return {"color": colour(str(name), index), "marker": marker(name, index),
            "linestyle": linestyle(name), "label": str(name)}


def state_colours(n_states: int) -> list[tuple[float, float, float, float]]:
    """``n_states`` distinct colours from :data:`STATE_COLORMAP`, state 1 first."""
    import matplotlib
    import numpy as np

    if n_states < 1:
        raise ValueError(f"state_colours needs at least one state, found {n_states}")
    cmap = matplotlib.colormaps[STATE_COLORMAP]
    return [tuple(c) for c in cmap(np.linspace(0.0, 0.9, n_states))]


def label(name: str) -> str:
    """A readable legend label: ``rocket_fist_bump`` -> ``rocket fist bump``."""
    return str(name).replace("_", " ")


def unit_suffix(unit: str, power: int = 1) -> str:
    """``" (m²)"`` for ``unit="m"``, ``power=2``; ``""`` when the unit is unknown."""
    if not unit:
        return ""
    return f" ({unit}{'²' if power == 2 else ''})"


def legend_outside(ax, **kwargs):
    """A legend right of ``ax``, outside its data (constrained layout makes room for it);
    None when nothing is labelled."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    options = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
               "fontsize": MIN_FONT_PT, "frameon": False}
    return ax.legend(handles, labels, **{**options, **kwargs})


def mark_simulated(fig, text: str = SIMULATED_LABEL):
    """Put ``SIMULATED`` at the start of the figure's title (figures of simulated data; the
    layout keeps room for it, above the panels and their legends). Call it after
    ``fig.suptitle``, whose text it keeps."""
    title = fig.get_suptitle()
    label = f"{text}: {title}" if title else text
    return fig.suptitle(label, fontsize=10, fontweight="bold",
                        color=OKABE_ITO["vermillion"], gid="simulated-label")


def is_simulated(fig) -> bool:
    """Whether :func:`mark_simulated` labelled ``fig``."""
    return fig.get_suptitle().startswith(SIMULATED_LABEL) and any(
        t.get_gid() == "simulated-label" for t in fig.texts)


class ShownText(NamedTuple):
    """The smallest text of a figure where the report shows it."""

    points: float  # its size (pt) as a reader sees it
    font_points: float  # its size (pt) in the figure
    text: str
    scale: float  # shown width / the figure's own width


def shown_scale(fig, column_px: float = COLUMN_PX, dpi: float = DPI) -> float:
    """How much larger than its own size a figure saved at ``dpi`` is shown in a column of
    ``column_px`` CSS pixels: its pixel width, capped at the column, over its width."""
    width_in = float(fig.get_figwidth())
    shown_px = min(width_in * dpi, float(column_px))
    return shown_px / (width_in * CSS_PX_PER_INCH)


def figure_texts(fig, laid_out: bool = False):
    """Every visible, non-empty text of ``fig`` after a layout pass (tick labels included;
    ``laid_out``: the figure was just drawn, no second pass)."""
    from matplotlib.text import Text

    if not laid_out:
        fig.draw_without_rendering()
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()
            and not (t.axes is not None and not t.axes.get_visible())]


def smallest_shown_text(fig, column_px: float = COLUMN_PX, dpi: float = DPI,
                        laid_out: bool = False) -> ShownText:
    """The smallest text of ``fig`` at the size a reader sees it in a ``column_px`` column
    (:func:`shown_scale`); ValueError for a figure without text."""
    return _smallest_of(figure_texts(fig, laid_out), fig, column_px, dpi)


def _smallest_of(texts, fig, column_px: float = COLUMN_PX, dpi: float = DPI) -> ShownText:
    """:func:`smallest_shown_text` of the texts ``texts`` of ``fig``."""
    if not texts:
        raise ValueError("the figure has no text to measure")
    smallest = min(texts, key=lambda t: t.get_fontsize())
    scale = shown_scale(fig, column_px, dpi)
    size = float(smallest.get_fontsize())
    return ShownText(size * scale, size, smallest.get_text(), scale)


def legends_over_data(fig, laid_out: bool = False) -> list[str]:
    """The legends of ``fig`` (their first label) whose box overlaps an axes' data area
    (``laid_out``: the figure was just drawn, no layout pass)."""
    if not laid_out:
        fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer() if hasattr(fig.canvas, "get_renderer") else None
    found = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None or not legend.get_visible():
            continue
        box = legend.get_window_extent(renderer)
        area = ax.get_window_extent(renderer)
        if box.overlaps(area):
            texts = legend.get_texts()
            found.append(texts[0].get_text() if texts else "(legend)")
    return found


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(7.0, 4.0), **kwargs):
    """A pyplot-free Figure in the report style and its axes array (always 2-D); a figure
    wider than :data:`MAX_FIGURE_WIDTH` is a ValueError (split it into rows). Matplotlib is
    imported, and the axes made, with the cyclic garbage collector paused (:func:`paused_gc`)."""
    if figsize[0] > MAX_FIGURE_WIDTH + 1e-9:
        raise ValueError(f"figure width {figsize[0]:g} in exceeds MAX_FIGURE_WIDTH "
                         f"{MAX_FIGURE_WIDTH:g} in: put its panels in rows")
    with paused_gc():
        import matplotlib
        from matplotlib.figure import Figure

        with matplotlib.rc_context(RC_PARAMS):
            fig = Figure(figsize=figsize, layout="constrained")
            axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


#: Keys of the facts :func:`save_figure` writes into every PNG (tEXt chunks), read back by
#: :func:`png_figure_facts`: the smallest font (pt, at the figure's own size) and its text,
#: the axis labels, whether it is labelled SIMULATED, its legends that cover data and the
#: colour of each legend entry.
FACT_KEYS = {"min_font_pt": "hsmm_study:min_font_pt", "min_font_text": "hsmm_study:min_font_text",
             "axis_labels": "hsmm_study:axis_labels", "simulated": "hsmm_study:simulated",
             "legends_over_data": "hsmm_study:legends_over_data",
             "legend_colours": "hsmm_study:legend_colours"}


def _handle_colour(handle) -> str | None:
    """The colour a legend handle shows: a line's, else a patch's or collection's face."""
    import numpy as np
    from matplotlib.colors import to_hex

    if hasattr(handle, "get_color") and hasattr(handle, "get_linestyle") \
            and not hasattr(handle, "get_facecolor"):
        return to_hex(handle.get_color())
    for getter in ("get_facecolor", "get_edgecolor", "get_color"):  # an error bar: its edge
        if hasattr(handle, getter):
            rgba = np.asarray(getattr(handle, getter)(), dtype=float).reshape(-1, 4)
            if rgba.size and rgba[0, 3] > 0:
                return to_hex(rgba[0])
    return None


def legend_colours(fig) -> dict[str, str]:
    """Legend label -> the colour its handle shows, over every legend of ``fig``."""
    legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
    out = {}
    for legend in legends:
        if legend is None:
            continue
        for handle, text in zip(legend.legend_handles, legend.get_texts(), strict=False):
            colour_ = _handle_colour(handle)
            if colour_ is not None:
                out[text.get_text()] = colour_
    return out


def axis_labels(fig) -> list[str]:
    """Every non-empty x/y label of the figure's visible axes (colour bars included)."""
    return [text for ax in fig.axes if ax.get_visible()
            for text in (ax.get_xlabel(), ax.get_ylabel()) if text.strip()]


def figure_facts(fig, laid_out: bool = False) -> dict[str, str]:
    """The PNG text chunks of ``fig`` (:data:`FACT_KEYS`); ``laid_out``: the figure was just
    drawn (by ``savefig``), so its layout is reused instead of computed again."""
    if not laid_out:
        fig.draw_without_rendering()
    texts = figure_texts(fig, laid_out=True)
    smallest = _smallest_of(texts, fig) if texts else None
    facts = {
        "min_font_pt": f"{smallest.font_points:g}" if smallest else "",
        "min_font_text": smallest.text if smallest else "",
        "axis_labels": "\n".join(axis_labels(fig)),
        "simulated": "yes" if is_simulated(fig) else "no",
        "legends_over_data": "\n".join(legends_over_data(fig, laid_out=True)),
        "legend_colours": "\n".join(f"{k}={v}" for k, v in legend_colours(fig).items()),
    }
    return {FACT_KEYS[k]: v for k, v in facts.items()}


def figure_metadata(fmt: str) -> dict | None:
    """Metadata for ``savefig`` that keeps a figure file byte-identical between runs (a
    PDF otherwise records its creation time)."""
    return {"CreationDate": None} if fmt == "pdf" else None


def png_with_text(png: bytes, chunks: dict[str, str]) -> bytes:
    """``png`` with a text chunk per ``chunks`` item before its image data (``tEXt`` when
    the text is Latin-1, else UTF-8 ``iTXt``), where readers find them without decoding the
    image; the image data are untouched."""
    import struct
    import zlib

    end = png.index(b"IDAT") - 4  # the first IDAT chunk's length field
    added = []
    for key, value in chunks.items():
        try:
            kind, data = b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1")
        except UnicodeEncodeError:
            kind, data = b"iTXt", key.encode("latin-1") + b"\0\0\0\0\0" + value.encode()
        added.append(struct.pack(">I", len(data)) + kind + data
                     + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    return png[:end] + b"".join(added) + png[end:]


class FigureFacts(NamedTuple):
    """What :func:`png_figure_facts` reads back from a PNG the package wrote."""

    width_px: int
    dpi: float
    min_font_pt: float
    min_font_text: str
    axis_labels: tuple[str, ...]
    simulated: bool
    legends_over_data: tuple[str, ...]
    legend_colours: dict[str, str]

    def shown_points(self, column_px: float = COLUMN_PX) -> float:
        """The smallest font (pt) as a reader sees it in a ``column_px`` column: an image
        is shown at its pixel width, at most the column's (see :func:`shown_scale`)."""
        width_in = self.width_px / self.dpi
        return self.min_font_pt * min(self.width_px, column_px) / (width_in * CSS_PX_PER_INCH)


def png_figure_facts(path: Path) -> FigureFacts:
    """The facts :func:`save_figure` wrote into the PNG ``path``; ValueError naming the file
    when it has none (not written by :func:`save_figure`)."""
    from PIL import Image

    with Image.open(path) as image:
        info, width = dict(image.info), image.size[0]
    if FACT_KEYS["min_font_pt"] not in info:
        raise ValueError(f"{path}: no figure facts ({FACT_KEYS['min_font_pt']}); not written "
                         "by hsmm_study.plotting.style.save_figure")
    dpi = float(info.get("dpi", (DPI, DPI))[0])

    def lines(key: str) -> tuple[str, ...]:
        return tuple(x for x in str(info.get(FACT_KEYS[key], "")).split("\n") if x)

    size = str(info[FACT_KEYS["min_font_pt"]])
    return FigureFacts(width, round(dpi, 1), float(size) if size else float("inf"),
                       str(info.get(FACT_KEYS["min_font_text"], "")), lines("axis_labels"),
                       info.get(FACT_KEYS["simulated"]) == "yes", lines("legends_over_data"),
                       dict(line.rsplit("=", 1) for line in lines("legend_colours")))


#: rcParams under which ``Figure.set_layout_engine(None)`` removes a figure's engine.
_NO_LAYOUT = {"figure.autolayout": False, "figure.constrained_layout.use": False}


def save_figure(fig, stem: Path, formats=FIGURE_FORMATS) -> list[Path]:
    """Write ``fig`` to ``stem.png`` (with its :func:`figure_facts`, taken from the layout
    of that one draw) and ``stem.pdf`` (atomically); returns the paths.

    The layout is computed once, at the PNG's resolution, and each format is drawn once
    from it: ``savefig`` of a figure with a layout engine (also the placeholder that
    ``set_layout_engine("none")`` leaves) lays it out or draws it hidden first, so the
    engine is removed for the saves and put back after them. The cyclic garbage collector
    is paused meanwhile (:func:`paused_gc`)."""
    import matplotlib

    stem = Path(stem)
    written = []
    engine, dpi = fig.get_layout_engine(), fig.dpi
    with paused_gc(), matplotlib.rc_context({**RC_PARAMS, **_NO_LAYOUT}):
        if engine is not None:
            fig.set_dpi(DPI)
            engine.execute(fig)
            fig.set_layout_engine(None)  # under _NO_LAYOUT: no engine, not a placeholder
        try:
            for fmt in formats:
                buffer = io.BytesIO()
                fig.savefig(buffer, format=fmt, dpi=DPI, metadata=figure_metadata(fmt))
                data = buffer.getvalue()
                if fmt == "png":
                    data = png_with_text(data, figure_facts(fig, laid_out=True))
                written.append(atomic_write_bytes(stem.with_suffix(f".{fmt}"), data))
        finally:
            if engine is not None:
                fig.set_layout_engine(engine)
                fig.set_dpi(dpi)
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
