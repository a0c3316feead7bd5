"""The one figure style: the palette, and text measured at the size the report shows it."""

from __future__ import annotations

import pytest
from matplotlib.colors import to_rgb

from hsmm_study.plotting import style


def _distance(a, b) -> float:
    return sum((x - y) ** 2 for x, y in zip(to_rgb(a), to_rgb(b), strict=True)) ** 0.5


@pytest.mark.parametrize("family", [style.INTERACTION_COLOURS, style.APPROACH_COLOURS,
                                    style.CONTROLLER_COLOURS, style.CLASSIFIER_COLOURS])
def test_each_family_has_distinct_colour_blind_safe_colours_and_markers(family):
    colours = list(family.values())
    safe = {*style.OKABE_ITO.values(), style.GREY}
    assert set(colours) <= safe
    assert len(set(colours)) == len(colours)
    markers = [style.marker(name) for name in family]
    assert len(set(markers)) == len(markers)  # the second channel tells them apart too


def test_a_name_has_one_colour_whatever_family_it_is_in():
    for family in (style.INTERACTION_COLOURS, style.APPROACH_COLOURS, style.CONTROLLER_COLOURS,
                   style.CLASSIFIER_COLOURS):
        for name, colour in family.items():
            assert style.colour(name) == colour
    # the pair: the hard-coded controller and hsmm_ik are far apart
    assert _distance(style.colour("hard_coded"), style.colour("hsmm_ik")) > 0.5
    assert style.colour("rocket_fist_bump") != style.colour("parachute_fist_bump")


def test_state_colours_never_repeat():
    for n in (1, 3, 8, 12):
        colours = style.state_colours(n)
        assert len(set(colours)) == n
    with pytest.raises(ValueError, match="at least one state"):
        style.state_colours(0)


def test_new_figure_refuses_a_figure_wider_than_the_column_allows():
    with pytest.raises(ValueError, match="exceeds MAX_FIGURE_WIDTH"):
        style.new_figure(1, 3, figsize=(15.0, 4.5))


def _figure(width, fontsize):
    fig, axes = style.new_figure(figsize=(width, 3.0))
    axes[0, 0].plot([0, 1], [0, 1])
    axes[0, 0].text(0.5, 0.5, "small", fontsize=fontsize)
    return fig


def test_the_smallest_text_is_measured_at_its_shown_size():
    # 15 in at 130 dpi is 1950 px, shown at 992 px: 992 / (15 * 96) of its size, as the
    # three-panel figures of the old report were
    wide = _figure(8.0, 9.0)
    wide.set_figwidth(15.0)
    shown = style.smallest_shown_text(wide, column_px=992)
    assert shown.font_points == 9.0 and shown.text == "small"
    assert shown.points == pytest.approx(9.0 * 992 / (15.0 * 96))
    assert shown.points < style.MIN_FONT_PT
    # a figure narrower than the column is shown at its pixel size: larger than its own
    narrow = style.smallest_shown_text(_figure(4.0, 9.0))
    assert narrow.points == pytest.approx(9.0 * 130 / 96)
    # the widest allowed figure still shows 9 pt text at 9 pt in a 768 px column
    widest = style.smallest_shown_text(_figure(style.MAX_FIGURE_WIDTH, 9.0), column_px=768)
    assert widest.points == pytest.approx(9.0)
    assert style.smallest_shown_text(_figure(6.0, 6.0)).text == "small"


def test_a_legend_over_the_data_is_found_and_one_outside_is_not():
    fig, axes = style.new_figure(figsize=(6.0, 3.0))
    axes[0, 0].plot([0, 1], [0, 1], label="hsmm")
    axes[0, 0].legend(loc="upper left")
    assert style.legends_over_data(fig) == ["hsmm"]
    style.legend_outside(axes[0, 0])
    assert style.legends_over_data(fig) == []


def test_saved_png_carries_its_facts_and_they_read_back(tmp_path):
    fig, axes = style.new_figure(figsize=(style.MAX_FIGURE_WIDTH, 3.0))
    axes[0, 0].plot([0, 1], [0, 4000], label="hsmm")
    axes[0, 0].set_ylabel("follower position MSE (mm²)")
    axes[0, 0].text(0.2, 0.2, "tiny", fontsize=7)
    style.mark_simulated(fig)
    png, _pdf = style.save_figure(fig, tmp_path / "f")
    facts = style.png_figure_facts(png)
    assert (facts.width_px, facts.dpi) == (style.MAX_FIGURE_WIDTH * style.DPI, style.DPI)
    assert (facts.min_font_pt, facts.min_font_text) == (7.0, "tiny")
    assert "follower position MSE (mm²)" in facts.axis_labels
    assert facts.simulated and facts.legends_over_data == ()
    assert facts.shown_points(768) == pytest.approx(7.0)
    assert facts.shown_points(992) == pytest.approx(7.0 * 992 / 768)
    # byte-identical when saved again (the facts are deterministic)
    again, _ = style.save_figure(fig, tmp_path / "g")
    assert again.read_bytes() == png.read_bytes()


def test_facts_from_the_saving_draw_equal_a_fresh_layout_and_leave_the_pixels(tmp_path):
    """save_figure takes the facts from the layout of its own PNG draw (no extra pass):
    they must equal those of a fresh layout pass, Unicode (iTXt) included, and the image
    must be savefig's pixel for pixel."""
    import io

    import numpy as np
    from PIL import Image

    fig, axes = style.new_figure(figsize=(6.0, 3.0))
    axes[0, 0].plot([0, 1], [0, 1], label="hsmm −12 % better")  # U+2212: not Latin-1
    axes[0, 0].legend(loc="upper left")  # over the data
    axes[0, 0].set_xlabel("time (s)")
    png, _pdf = style.save_figure(fig, tmp_path / "f")
    facts = style.png_figure_facts(png)
    fresh = style.figure_facts(fig)
    assert facts.legends_over_data == ("hsmm −12 % better",)
    assert fresh[style.FACT_KEYS["legends_over_data"]] == "hsmm −12 % better"
    assert fresh[style.FACT_KEYS["min_font_pt"]] == f"{facts.min_font_pt:g}"
    assert fresh[style.FACT_KEYS["axis_labels"]].split("\n") == list(facts.axis_labels)
    plain = io.BytesIO()
    fig.savefig(plain, format="png", dpi=style.DPI)
    with Image.open(png) as saved, Image.open(plain) as reference:
        np.testing.assert_array_equal(np.asarray(saved), np.asarray(reference))


def test_a_png_without_facts_is_named(tmp_path):
    from PIL import Image

    path = tmp_path / "plain.png"
    Image.new("RGB", (4, 4)).save(path)
    with pytest.raises(ValueError, match="plain.png: no figure facts"):
        style.png_figure_facts(path)


def test_legend_colours_read_lines_bars_and_error_bars():
    fig, axes = style.new_figure(figsize=(6.0, 3.0))
    ax = axes[0, 0]
    ax.plot([0, 1], [0, 1], label="line", color="#009e73")
    ax.bar([0], [1], label="bar", color="#e69f00", hatch="//")
    ax.errorbar([0, 1], [1, 2], yerr=[0.1, 0.1], label="err", color="#0072b2")
    style.legend_outside(ax)
    assert style.legend_colours(fig) == {"line": "#009e73", "bar": "#e69f00", "err": "#0072b2"}


def test_save_figure_lays_the_figure_out_once_for_every_format(tmp_path, monkeypatch):
    """One layout pass serves the PNG and the PDF (savefig alone lays the figure out again
    for each format); the figure keeps its layout engine and resolution."""
    fig, axes = style.new_figure(1, 2, figsize=(6.0, 3.0))
    axes[0, 0].plot([0, 1], [0, 1])
    axes[0, 1].set_title("a title")
    engine, dpi = fig.get_layout_engine(), fig.dpi
    passes = []
    execute = type(engine).execute

    def counted(self, figure):
        passes.append(figure)
        return execute(self, figure)

    monkeypatch.setattr(type(engine), "execute", counted)
    png, pdf = style.save_figure(fig, tmp_path / "f")
    assert passes == [fig]
    assert pdf.read_bytes().startswith(b"%PDF") and png.stat().st_size > 0
    assert fig.get_layout_engine() is engine and fig.dpi == dpi
