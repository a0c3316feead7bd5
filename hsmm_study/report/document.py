"""The report as a list of blocks, rendered to Markdown and to self-contained HTML.

Blocks: :class:`Heading`, :class:`Paragraph`, :class:`Table` (a DataFrame whose cells are
already formatted, with the CSV that holds the full-precision numbers), :class:`Figure` (a
PNG beside the report; embedded as base64 in the HTML), :class:`Code`. Numbers are
formatted once, by :func:`format_number`.
"""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

#: Significant digits of every number shown in the report.
DIGITS = 4
MISSING_CELL = "–"
#: Opens the list of a table's constant columns in its caption.
CONSTANTS_PREFIX = "Same in every row:"


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph (lines starting ``- `` make a list); ``alert`` marks a warning the
    reader must not miss (a quote in Markdown, a red box in HTML)."""

    text: str
    alert: bool = False


@dataclass(frozen=True)
class Code:
    text: str


@dataclass(frozen=True)
class Table:
    """A formatted table; ``csv`` is its full-precision file relative to the report;
    ``constants`` the ``(column, shown value)`` pairs of columns with one value in every
    row, shown in the caption instead of as columns (:func:`split_constant_columns`)."""

    caption: str
    frame: pd.DataFrame
    csv: str
    constants: tuple[tuple[str, str], ...] = ()

    @property
    def full_caption(self) -> str:
        """The caption followed by the constant columns (:data:`CONSTANTS_PREFIX`)."""
        if not self.constants:
            return self.caption
        pairs = "; ".join(f"`{name}` = {value}" for name, value in self.constants)
        return f"{self.caption.rstrip('. ')}. {CONSTANTS_PREFIX} {pairs}"


@dataclass(frozen=True)
class Figure:
    """A figure; ``png`` and ``pdf`` (None when the run wrote no PDF) relative to the report."""

    caption: str
    png: str
    pdf: str | None = None


Block = Heading | Paragraph | Code | Table | Figure



def embedded_png(png: bytes) -> bytes:
    """The copy of a figure embedded in the HTML report: the PNG quantised to a 256-colour
    palette (no dithering; plots have few colours), about a third of the size, or the PNG
    itself when that is not smaller. The PNG files beside the report keep full colour."""
    import io

    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB")
    palette = image.quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                             dither=Image.Dither.NONE)
    buffer = io.BytesIO()
    palette.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue() if buffer.tell() < len(png) else png

def format_number(value, digits: int = DIGITS) -> str:
    """``value`` with ``digits`` significant digits; integers as integers; NaN as ``–``."""
    if value is None or isinstance(value, str):
        return MISSING_CELL if value is None else value
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    number = float(value)
    if math.isnan(number):
        return MISSING_CELL
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    if number == int(number) and abs(number) < 10**digits:
        return str(int(number))
    return f"{number:.{digits}g}"


def _column_cell(value, digits: int, integral: bool) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)  # counts and sizes exactly
    if isinstance(value, float) and math.isfinite(value) and not (
            integral and abs(value) < 10**digits):
        text = f"{value:#.{digits}g}"  # '#' keeps trailing zeros: the same digits per cell
        return text.replace(".e", "e").rstrip(".")
    return format_number(value, digits)


def format_column(values: pd.Series, digits: int = DIGITS) -> pd.Series:
    """The cells of one column as text, with the same number of significant digits in
    each: integers exactly (and a float column whose every value is a whole number below
    ``10**digits``) as integers, every other float with ``digits`` significant digits
    (trailing zeros kept, so ``0.5`` is ``0.5000`` beside ``0.1235``); text unchanged."""
    floats = [v for v in values if isinstance(v, float) and math.isfinite(v)]
    integral = all(v == int(v) for v in floats)
    return values.map(lambda v: _column_cell(v, digits, integral)).astype(str)


def format_frame(frame: pd.DataFrame, digits: int = DIGITS) -> pd.DataFrame:
    """Every cell of ``frame`` as text, column by column (:func:`format_column`)."""
    return frame.apply(lambda col: format_column(col, digits)).astype(str)


def _constant_cell(value, digits: int) -> str:
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        return str(int(value))
    return format_number(value, digits)


def split_constant_columns(frame: pd.DataFrame, shown: pd.DataFrame,
                           digits: int = DIGITS) -> tuple[pd.DataFrame,
                                                          tuple[tuple[str, str], ...]]:
    """``shown`` (``frame`` formatted) without the columns that show one value in every
    row, and those columns as ``(name, value)`` pairs for the caption (an integer exactly,
    else through :func:`format_number`: no column to keep its digits consistent with). Tables of one
    row, and a table whose every column is constant, are returned whole."""
    if len(shown) < 2:
        return shown, ()
    constant = [c for c in shown.columns if shown[c].nunique(dropna=False) == 1]
    if len(constant) == len(shown.columns):
        return shown, ()
    pairs = tuple((str(c), _constant_cell(frame[c].iloc[0], digits)) for c in constant)
    return shown.drop(columns=constant), pairs


def _escape_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table of already formatted cells."""
    header = "| " + " | ".join(_escape_cell(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(_escape_cell(v) for v in row) + " |"
            for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows])


def to_markdown(blocks: list[Block]) -> str:
    """The report as Markdown (figures linked to their PNG, tables inline)."""
    out = []
    for block in blocks:
        if isinstance(block, Heading):
            out.append(f"{'#' * block.level} {block.text}")
        elif isinstance(block, Paragraph):
            out.append("> " + block.text.replace("\n", "\n> ") if block.alert else block.text)
        elif isinstance(block, Code):
            out.append(f"```\n{block.text}\n```")
        elif isinstance(block, Table):
            out.append(f"*{block.full_caption}* (full precision: [`{block.csv}`]({block.csv}))"
                       "\n\n"
                       + markdown_table(block.frame))
        elif isinstance(block, Figure):
            pdf = f" ([PDF]({block.pdf}))" if block.pdf else ""
            out.append(f"![{block.caption}]({block.png})\n\n*{block.caption}*{pdf}")
        else:
            raise TypeError(f"unknown report block {type(block).__name__}")
    return "\n\n".join(out) + "\n"


_INLINE = [
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)"), r'<a href="\2">\1</a>'),
]


def _inline_html(text: str) -> str:
    text = html.escape(text, quote=False)
    for pattern, replacement in _INLINE:
        text = pattern.sub(replacement, text)
    return text


def _paragraph_html(block: Paragraph) -> str:
    lines = block.text.splitlines()
    if lines and all(line.startswith("- ") for line in lines):
        items = "".join(f"<li>{_inline_html(line[2:])}</li>" for line in lines)
        return f"<ul>{items}</ul>"
    opening = '<p class="alert">' if block.alert else "<p>"
    return f"{opening}{_inline_html(block.text)}</p>"


#: The report's stylesheet. Screen: a 62rem text column; a table wider than it scrolls in
#: its own container (``.table-wrap``), never the page. Print: A4 landscape, every table
#: at the font size :func:`print_font_pt` gives it (``--print-font``), so no column is cut.
_CSS = """body{font-family:system-ui,sans-serif;max-width:62rem;margin:2rem auto;padding:0 1rem;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:.5rem 0 1.5rem;font-size:.85rem;
font-variant-numeric:tabular-nums}th,td{border:1px solid #ccc;padding:.2rem .5rem;text-align:right;
vertical-align:top}td{white-space:nowrap}th{background:#f3f3f3}th.text,td.text{text-align:left;
white-space:normal}img{max-width:100%;height:auto}figure{margin:1rem 0 2rem}
figcaption{font-style:italic;font-size:.9rem;text-align:left}figure.table{margin:.5rem 0 1.5rem}
figure.table table{margin:.2rem 0 0}code{background:#f3f3f3;
padding:0 .2rem}pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;font-size:.8rem}
.table-wrap{max-width:100%;overflow-x:auto}.alert{border-left:4px solid #c0392b;background:#fdf0ee;
padding:.4rem .7rem}
@page{size:A4 landscape;margin:10mm}
@media print{body{max-width:none;margin:0;padding:0;font-size:9pt}.table-wrap{overflow:visible}
table{font-size:var(--print-font,7pt);max-width:100%}figure.table figcaption{font-size:8pt;
break-after:avoid}
th,td{padding:1px 2px}
figure:not(.table),tr{break-inside:avoid}img{max-width:100%;max-height:17cm;object-fit:contain}
pre{white-space:pre-wrap;overflow-wrap:anywhere}}"""

#: Printable width of an A4 landscape page with 10 mm margins, in points (277 mm).
PRINT_WIDTH_PT = 277 / 25.4 * 72
#: Largest and smallest font size of a printed table, in points.
PRINT_FONT_PT = (7.5, 4.5)
#: Below this size a printed table breaks its headers (at ``_``) and text cells (at spaces)
#: instead of getting smaller.
PRINT_FONT_PREFERRED_PT = 5.5
#: Width of one character in em (DejaVu Sans digits are 0.64 em; a margin over that), and
#: of a cell's padding and border in points.
CHAR_EM, CELL_PAD_PT = 0.66, 5.5
#: Characters per line of a printed text cell of several words (it wraps at spaces).
TEXT_WRAP_CHARS = 40


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return text in ("inf", "-inf")
    return True


def text_columns(frame: pd.DataFrame) -> list[bool]:
    """Per column of a formatted table: True when no shown cell is a number (left-aligned)."""
    return [not any(_is_number(str(v)) for v in frame[c] if str(v) != MISSING_CELL)
            and frame[c].astype(str).ne(MISSING_CELL).any() for c in frame.columns]


def _plain(text: str) -> str:
    return re.sub(r"[`*]", "", str(text))


def print_font_pt(frame: pd.DataFrame) -> float:
    """The font size (pt) at which a formatted table fits the printed page's width: the
    largest up to :data:`PRINT_FONT_PT`'s maximum at which it fits unbroken; when that is
    below :data:`PRINT_FONT_PREFERRED_PT`, the size at which it fits with its headers
    broken at ``_`` and its text cells at spaces (numbers and words never break), down to
    :data:`PRINT_FONT_PT`'s minimum."""
    texts = text_columns(frame)
    natural = shortest = 0.0
    for column, is_text in zip(frame.columns, texts, strict=True):
        cells = [_plain(v) for v in frame[column]]
        header = _plain(column)
        parts = [len(p) + 1 for p in header.split("_")]
        words = [len(w) for cell in cells for w in (cell.split() if is_text else [cell])]
        unbreakable = max([*parts, *words, 1])
        longest = max(map(len, cells), default=0)
        if is_text:  # prose wraps at spaces anyway: a column of TEXT_WRAP_CHARS suffices
            longest = min(longest, max(TEXT_WRAP_CHARS, unbreakable))
        widest = max(len(header), longest)
        natural += widest * CHAR_EM
        shortest += unbreakable * CHAR_EM
    room = PRINT_WIDTH_PT - CELL_PAD_PT * len(frame.columns)
    largest, smallest = PRINT_FONT_PT
    fits_unbroken = room / max(natural, 1e-9)
    if fits_unbroken >= PRINT_FONT_PREFERRED_PT:
        return round(min(largest, fits_unbroken), 1)
    fits_broken = room / max(shortest, 1e-9)
    return round(max(smallest, fits_unbroken, min(PRINT_FONT_PREFERRED_PT, fits_broken)), 1)


def _breakable(html_text: str) -> str:
    """``html_text`` with a line-break opportunity after every ``_`` outside tags."""
    parts = re.split(r"(<[^>]+>)", html_text)
    return "".join(p if p.startswith("<") else p.replace("_", "_<wbr>") for p in parts)


def _table_html(block: Table) -> str:
    """A table under its caption, in a horizontal-scroll container (the caption stays in
    the text column): text columns left-aligned, numbers right (never broken), headers
    breakable after ``_``, backticks rendered as code, its print font size
    (:func:`print_font_pt`) as ``--print-font``."""
    texts = text_columns(block.frame)
    kinds = [' class="text"' if is_text else "" for is_text in texts]
    head = "".join(f"<th{k}>{_breakable(_inline_html(str(c)))}</th>"
                   for c, k in zip(block.frame.columns, kinds, strict=True))
    rows = "".join("<tr>" + "".join(f"<td{k}>{_inline_html(str(v))}</td>"
                                    for v, k in zip(row, kinds, strict=True)) + "</tr>"
                   for row in block.frame.itertuples(index=False))
    font = print_font_pt(block.frame)
    return (f'<figure class="table"><figcaption>{_inline_html(block.full_caption)} (<code>'
            f'{html.escape(block.csv)}</code>)</figcaption><div class="table-wrap">'
            f'<table style="--print-font:{font:g}pt"><thead><tr>{head}</tr></thead>'
            f"<tbody>{rows}</tbody></table></div></figure>")


def to_html(blocks: list[Block], folder: Path, title: str) -> str:
    """The report as one self-contained HTML page; PNGs under ``folder`` are embedded."""
    body = []
    for block in blocks:
        if isinstance(block, Heading):
            body.append(f"<h{block.level}>{_inline_html(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            body.append(_paragraph_html(block))
        elif isinstance(block, Code):
            body.append(f"<pre>{html.escape(block.text)}</pre>")
        elif isinstance(block, Table):
            body.append(_table_html(block))
        elif isinstance(block, Figure):
            png = embedded_png((Path(folder) / block.png).read_bytes())
            data = base64.b64encode(png).decode("ascii")
            body.append(f'<figure><img alt="{html.escape(block.caption)}" '
                        f'src="data:image/png;base64,{data}"><figcaption>'
                        f"{_inline_html(block.caption)}</figcaption></figure>")
        else:
            raise TypeError(f"unknown report block {type(block).__name__}")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>"
            f"{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
