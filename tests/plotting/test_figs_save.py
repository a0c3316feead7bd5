"""save_figure draws each format once, writes what a plain savefig writes, and pauses the
cyclic garbage collector only while it works."""

from __future__ import annotations

import gc
import io

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from hsmm_study.plotting import style


def _figure():
    """A figure with what the experiments' figures hold: an automatically placed title,
    a legend outside the data, an image and text in its cells, a figure legend."""
    fig, axes = style.new_figure(1, 2, figsize=(6.0, 3.0))
    left, right = axes[0]
    left.plot([0, 1, 2], [0.2, 0.5, 0.4], **style.series_style("hsmm"))
    left.set_title("a title placed by matplotlib")
    style.legend_outside(left)
    right.imshow(np.array([[0.1, 0.9], [0.6, 0.3]]), cmap="Blues")
    for (i, j), value in np.ndenumerate([[1, 9], [6, 3]]):
        right.text(j, i, str(value), ha="center", va="center", in_layout=False)
    fig.legend(*left.get_legend_handles_labels(), loc="outside lower center")
    return fig


def _savefig_after_one_layout(fig) -> dict[str, bytes]:
    """The files of the former save_figure: one layout pass, then ``savefig`` per format
    with the placeholder engine that ``set_layout_engine("none")`` leaves."""
    import matplotlib

    out = {}
    with matplotlib.rc_context(style.RC_PARAMS):
        fig.set_dpi(style.DPI)
        fig.get_layout_engine().execute(fig)
        fig.set_layout_engine("none")
        for fmt in style.FIGURE_FORMATS:
            buffer = io.BytesIO()
            fig.savefig(buffer, format=fmt, dpi=style.DPI, metadata=style.figure_metadata(fmt))
            out[fmt] = buffer.getvalue()
    return out


def _pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as image:
        return np.asarray(image.convert("RGBA"))


@pytest.fixture(scope="module")
def recorded_save(tmp_path_factory):
    """One save_figure of :func:`_figure` with the collector enabled before it, each draw
    recorded: (renderer type, collector enabled); the figure's engine before and after,
    and whether the collector was enabled right after the save."""
    fig = _figure()
    engine = fig.get_layout_engine()
    draws = []
    draw = Figure.draw

    def recorded(self, renderer):
        draws.append((type(renderer).__name__, gc.isenabled()))
        return draw(self, renderer)

    was = gc.isenabled()
    gc.enable()
    try:
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(Figure, "draw", recorded)
            style.save_figure(fig, tmp_path_factory.mktemp("save") / "f")
        enabled_after = gc.isenabled()
    finally:
        (gc.enable if was else gc.disable)()
    return {"engine": engine, "engine_after": fig.get_layout_engine(), "draws": draws,
            "enabled_after": enabled_after}


def test_save_figure_draws_each_format_once(recorded_save):
    """savefig draws a figure that has a layout engine (the "none" placeholder too) once
    hidden before its real draw; save_figure removes the engine for its saves."""
    assert len(recorded_save["draws"]) == len(style.FIGURE_FORMATS)
    assert recorded_save["engine_after"] is recorded_save["engine"]


def test_save_figure_writes_what_savefig_writes_after_the_same_layout(tmp_path):
    """Dropping the hidden draws changes no pixel of the PNG and no byte of the PDF."""
    png, pdf = style.save_figure(_figure(), tmp_path / "f")
    plain = _figure()
    expected = _savefig_after_one_layout(plain)
    assert np.array_equal(_pixels(png.read_bytes()), _pixels(expected["png"]))
    assert pdf.read_bytes() == expected["pdf"]
    # and the PNG is the same file apart from the facts save_figure adds before its data
    # (the facts of the plainly saved figure, laid out once as save_figure lays it out)
    facts = style.figure_facts(plain, laid_out=True)
    assert png.read_bytes() == style.png_with_text(expected["png"], facts)


@pytest.mark.parametrize("enabled", [True, False])
def test_paused_gc_pauses_the_collector_and_restores_its_state(enabled):
    was = gc.isenabled()
    try:
        (gc.enable if enabled else gc.disable)()
        with style.paused_gc():
            assert not gc.isenabled()
        assert gc.isenabled() == enabled
        with pytest.raises(RuntimeError), style.paused_gc():
            raise RuntimeError("the state comes back after an error too")
        assert gc.isenabled() == enabled
    finally:
        (gc.enable if was else gc.disable)()


def test_save_figure_draws_with_the_collector_paused(recorded_save):
    states = [enabled for _renderer, enabled in recorded_save["draws"]]
    assert states and not any(states)
    assert recorded_save["enabled_after"]
