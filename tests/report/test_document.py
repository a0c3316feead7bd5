"""The report's document model: number formatting, Markdown round trip, HTML, runs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hsmm_study.plotting.style import colour, save_figure
from hsmm_study.report.document import (
    MISSING_CELL,
    Figure,
    Heading,
    Paragraph,
    Table,
    format_frame,
    format_number,
    to_html,
    to_markdown,
)
from hsmm_study.report.runs import find_runs
from hsmm_study.results import atomic_write_csv
from tests.report.markdown import parse_markdown_tables


@pytest.mark.parametrize("value", [0.0012345678, 98.7, 1234567.0, -3.25e-9, 12.0])
def test_format_number_keeps_four_significant_digits(value):
    shown = format_number(value)
    assert math.isclose(float(shown), value, rel_tol=5e-4)
    digits = shown.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    assert len(digits) <= 4


def test_format_number_special_values():
    assert format_number(float("nan")) == MISSING_CELL
    assert format_number(None) == MISSING_CELL
    assert format_number(True) == "yes" and format_number(np.False_) == "no"
    assert format_number(7) == "7"
    assert format_number(float("inf")) == "inf"


def test_markdown_tables_round_trip_with_pipes_and_captions():
    frame = pd.DataFrame({"name": ["a|b", "c"], "value": [0.5, float("nan")]})
    shown = format_frame(frame)
    text = to_markdown([Heading("T", 1), Table("caption", shown, "tables/t.csv"),
                        Paragraph("after")])
    [(link, cells)] = parse_markdown_tables(text)
    assert link == "tables/t.csv"
    assert cells["name"].tolist() == ["a|b", "c"]
    assert cells["value"].tolist() == ["0.5000", MISSING_CELL]


def test_columns_show_the_same_significant_digits_in_every_cell():
    frame = pd.DataFrame({"mean": [0.5, 0.123456, 12.3456, 1.2e-10, 1234.0, float("nan")],
                          "n": [1, 2, 25273499, 4, 5, 6],
                          "whole": [0.0, 2.0, 3.0, 4.0, 5.0, float("nan")],
                          "mixed": [1.0, 0.25, -0.45, 2.0, 3.0, 4.0]})
    shown = format_frame(frame)
    assert shown["mean"].tolist() == ["0.5000", "0.1235", "12.35", "1.200e-10", "1234",
                                      MISSING_CELL]
    assert shown["n"].tolist() == ["1", "2", "25273499", "4", "5", "6"]
    assert shown["whole"].tolist() == ["0", "2", "3", "4", "5", MISSING_CELL]
    assert shown["mixed"].tolist() == ["1.000", "0.2500", "-0.4500", "2.000", "3.000", "4.000"]
    for column in ("mean", "mixed"):  # 4 significant digits in every finite cell
        for text in shown[column]:
            if text != MISSING_CELL:
                digits = text.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
                assert len(digits) == 4 or text.startswith("0.") and len(digits) <= 4, text


def ctx_constants(frame, folder):
    from hsmm_study.report.context import Context

    return Context(runs={}, out_dir=folder).table(frame, "c", "caption").constants


def test_constant_columns_move_into_the_caption_and_read_back(tmp_path):
    from hsmm_study.report.context import Context

    frame = pd.DataFrame({"height_offset": [-0.45, -0.45], "interaction": ["a", "b"],
                          "self_transition": [0.0, 0.0], "note": [float("nan")] * 2,
                          "mean": [0.5, 0.25]})
    extra = pd.DataFrame({"flag": [True, True], "size": [25273499, 25273499], "k": [1, 2]})
    assert ctx_constants(extra, tmp_path) == (("flag", "yes"), ("size", "25273499"))
    ctx = Context(runs={}, out_dir=tmp_path)
    block = ctx.table(frame, "t", "Trial metrics")
    assert list(block.frame.columns) == ["interaction", "mean"]
    assert block.constants == (("height_offset", "-0.45"), ("self_transition", "0"),
                               ("note", MISSING_CELL))
    text = to_markdown([block])
    assert "*Trial metrics. Same in every row: `height_offset` = -0.45; `self_transition` " \
           "= 0; `note` = –* (full precision" in text
    assert (tmp_path / "tables" / "t.md").read_text(encoding="utf-8").startswith(
        block.full_caption + "\n")
    assert list(pd.read_csv(tmp_path / "tables" / "t.csv").columns) == list(frame.columns)
    [(link, cells)] = parse_markdown_tables(text)
    assert link == "tables/t.csv"
    assert cells.to_dict("list") == {"interaction": ["a", "b"], "mean": ["0.5000", "0.2500"],
                                     "height_offset": ["-0.45"] * 2,
                                     "self_transition": ["0"] * 2, "note": [MISSING_CELL] * 2}
    html = to_html([block], tmp_path, "title")
    assert "Same in every row: <code>height_offset</code> = -0.45;" in html
    assert "<th>height_<wbr>offset</th>" not in html
    # one row, or every column constant: nothing to move
    assert ctx.table(frame.iloc[:1], "one", "c").constants == ()
    assert ctx.table(frame[["height_offset", "note"]], "all", "c").constants == ()


def test_html_embeds_figures_and_escapes_text(tmp_path):
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure()
    fig.subplots().plot([0, 1], [1, 0])
    png, pdf = save_figure(fig, tmp_path / "figures" / "line")
    assert png.stat().st_size > 0 and pdf.read_bytes().startswith(b"%PDF")
    html = to_html([Paragraph("a < b and `code`"), Figure("cap", "figures/line.png",
                                                          "figures/line.pdf")],
                   tmp_path, "title")
    assert "a &lt; b and <code>code</code>" in html
    assert html.count("data:image/png;base64,") == 1


def test_html_tables_scroll_align_text_left_and_render_code(tmp_path):
    frame = format_frame(pd.DataFrame({"model": ["`hsmm`", "hmm"], "p": [0.5, float("nan")],
                                       "note": [MISSING_CELL, "ok"]}))
    html = to_html([Table("cap", frame, "tables/t.csv")], tmp_path, "title")
    assert '<div class="table-wrap"><table style="--print-font:' in html
    assert "</table></div>" in html
    assert '<th class="text">model</th><th>p</th><th class="text">note</th>' in html
    assert '<td class="text"><code>hsmm</code></td><td>0.5000</td>' in html
    assert "@media print" in html and "overflow-x:auto" in html


def test_wide_tables_print_in_smaller_type_and_break_headers_not_numbers(tmp_path):
    from hsmm_study.report.document import PRINT_FONT_PT, print_font_pt

    narrow = format_frame(pd.DataFrame({"interaction": ["hand_wave"], "mean_diff": [0.5]}))
    wide = format_frame(pd.DataFrame({f"metric_number_{i}": [-13.9612 * i] for i in range(24)}
                                     | {"controller": ["hard_coded"]}))
    assert print_font_pt(narrow) == PRINT_FONT_PT[0]
    prose = format_frame(pd.DataFrame({"run": ["a"], "data": [" ".join(["recorded"] * 60)]}))
    assert print_font_pt(prose) == PRINT_FONT_PT[0]  # prose wraps at spaces: no smaller type
    assert PRINT_FONT_PT[1] <= print_font_pt(wide) < print_font_pt(narrow)
    html = to_html([Table("cap", wide, "tables/w.csv")], tmp_path, "title")
    assert f'<table style="--print-font:{print_font_pt(wide):g}pt">' in html
    assert "<th>metric_<wbr>number_<wbr>3</th>" in html
    assert "<td>-41.88</td>" in html  # numbers carry no break opportunity
    assert '<td class="text">hard_coded</td>' in html  # breaks only where printing needs
    assert "table{font-size:var(--print-font" in html


def test_alert_paragraphs_stand_out_in_both_formats(tmp_path):
    blocks = [Paragraph("**Uncommitted changes:** run a", alert=True), Paragraph("plain")]
    assert to_markdown(blocks) == "> **Uncommitted changes:** run a\n\nplain\n"
    html = to_html(blocks, tmp_path, "title")
    assert '<p class="alert"><strong>Uncommitted changes:</strong> run a</p><p>' not in html
    assert '<p class="alert"><strong>Uncommitted changes:</strong> run a</p>' in html
    assert "<p>plain</p>" in html


def test_colours_are_shared_and_validated():
    assert colour("position_only") != colour("hsmm")
    assert colour("hmm") != colour("hsmm")
    assert colour("unknown_a", 0) != colour("unknown_b", 1)
    with pytest.raises(TypeError, match="colour expects a name"):
        colour(3)


def test_find_runs_rejects_a_missing_folder_and_skips_incomplete_jobs(tmp_path):
    with pytest.raises(ValueError, match="not a folder"):
        find_runs(tmp_path / "absent")
    atomic_write_csv(pd.DataFrame({"x": [1]}), tmp_path / "job" / "results.csv")
    assert find_runs(tmp_path) == {}


def test_a_headline_run_is_split_into_its_experiments(tmp_path):
    from hsmm_study.results import write_manifest, write_results

    folder = tmp_path / "headline"
    rows = pd.DataFrame({"experiment": ["model_comparison", "noise_test"], "run_id": ["r", "r"],
                         "seed": [0, 0], "dataset": ["synthetic"] * 2,
                         "interaction": ["handshake"] * 2, "approach": ["hsmm", "hsmm"],
                         "metric": ["mse_position"] * 2, "value": [0.1, 0.2]})
    write_results(rows, folder)
    write_manifest(folder, {"seed": 0, "experiment": {"name": "headline"}}, seed=0,
                   wall_time=1.0)
    runs = find_runs(tmp_path)
    assert sorted(runs) == ["model_comparison", "noise_test"]
    [noise] = runs["noise_test"]
    assert noise.folder == folder / "noise_test" and noise.parent == folder
    assert noise.results["value"].tolist() == [0.2]
    assert "experiment" not in noise.results.columns


def test_a_table_of_an_older_version_is_missing_with_the_new_column_names(tmp_path):
    from hsmm_study.report.context import MissingTable, run_table
    from hsmm_study.results import write_manifest, write_results

    folder = tmp_path / "model_comparison"
    write_results(pd.DataFrame({"run_id": ["r"], "seed": [0], "dataset": ["synthetic"],
                                "interaction": ["handshake"], "approach": ["hsmm"],
                                "metric": ["mse_position"], "value": [0.1]}), folder)
    write_manifest(folder, {"seed": 0, "experiment": {"name": "model_comparison"}}, seed=0,
                   wall_time=1.0)
    atomic_write_csv(pd.DataFrame({"interaction": ["handshake"], "model": ["hmm"],
                                   "baseline": ["hsmm"], "mean": [0.1]}),
                     folder / "statistics.csv")
    [run] = find_runs(tmp_path)["model_comparison"]
    with pytest.raises(MissingTable, match="'model' is now 'approach'.*'baseline' is now "
                                           "'against'"):
        run_table([run], "statistics.csv")


def test_constant_repeats_are_flagged_and_varying_ones_are_not():
    from hsmm_study.report.context import constant_repeats_note

    stats = pd.DataFrame({"n": [3, 3], "sd": [0.0, float("nan")]})
    [note] = constant_repeats_note(stats)
    assert "no value varied over the repeats" in note.text
    assert constant_repeats_note(stats.assign(sd=[0.0, 0.1])) == []
    assert constant_repeats_note(stats.assign(n=[1, 1])) == []


def test_saved_figures_are_byte_identical_between_runs(tmp_path, monkeypatch):
    """No creation time in the files: two runs at different times write the same bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hsmm_study.plotting.style import save_figure

    contents = []
    for name, epoch in (("a", "1000000000"), ("b", "1700000000")):
        monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)  # matplotlib's clock for PDF dates
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0])
        paths = save_figure(fig, tmp_path / name)
        plt.close(fig)
        contents.append([p.read_bytes() for p in paths])
    assert contents[0] == contents[1]


def test_embedded_figures_are_smaller_and_still_the_same_picture():
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    from hsmm_study.report.document import embedded_png

    fig, ax = plt.subplots()
    ax.plot(np.linspace(0, 1, 200), np.sin(np.linspace(0, 9, 200)))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=130)
    plt.close(fig)
    png = buffer.getvalue()
    small = embedded_png(png)
    assert len(small) < len(png)
    before = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    after = np.asarray(Image.open(io.BytesIO(small)).convert("RGB"), dtype=float)
    assert before.shape == after.shape
    assert np.abs(before - after).mean() < 2.0  # of 255: the same picture
