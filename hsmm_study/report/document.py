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

import pandas as pd

#: Significant digits of every number shown in the report.
DIGITS = 4
MISSING_CELL = "–"


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Code:
    text: str


@dataclass(frozen=True)
class Table:
    """A formatted table; ``csv`` is its full-precision file relative to the report."""

    caption: str
    frame: pd.DataFrame
    csv: str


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
    if isinstance(value, bool):
        return "yes" if value else "no"
    number = float(value)
    if math.isnan(number):
        return MISSING_CELL
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    if number == int(number) and abs(number) < 10**digits:
        return str(int(number))
    return f"{number:.{digits}g}"


def format_frame(frame: pd.DataFrame, digits: int = DIGITS) -> pd.DataFrame:
    """Every cell of ``frame`` as text (numbers through :func:`format_number`)."""
    return frame.apply(lambda col: col.map(lambda v: format_number(v, digits))).astype(str)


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
            out.append(block.text)
        elif isinstance(block, Code):
            out.append(f"```\n{block.text}\n```")
        elif isinstance(block, Table):
            out.append(f"*{block.caption}* (full precision: [`{block.csv}`]({block.csv}))\n\n"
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


def _paragraph_html(text: str) -> str:
    lines = text.splitlines()
    if lines and all(line.startswith("- ") for line in lines):
        items = "".join(f"<li>{_inline_html(line[2:])}</li>" for line in lines)
        return f"<ul>{items}</ul>"
    return f"<p>{_inline_html(text)}</p>"


_CSS = """body{font-family:system-ui,sans-serif;max-width:62rem;margin:2rem auto;padding:0 1rem;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:.5rem 0 1.5rem;font-size:.85rem}
th,td{border:1px solid #ccc;padding:.2rem .5rem;text-align:right}th{background:#f3f3f3}
td:first-child,th:first-child{text-align:left}img{max-width:100%}figure{margin:1rem 0 2rem}
figcaption,caption{font-style:italic;font-size:.9rem;text-align:left}code{background:#f3f3f3;
padding:0 .2rem}pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;font-size:.8rem}
.table-wrap{max-width:100%;overflow-x:auto}th.text,td.text{text-align:left}
@page{size:A4 landscape;margin:10mm}
@media print{body{max-width:none;margin:0;padding:0;font-size:9pt}.table-wrap{overflow:visible}
table{font-size:6.5pt;width:100%}th,td{padding:1px 3px;overflow-wrap:anywhere}
figure,tr{break-inside:avoid}img{max-width:100%;max-height:17cm}pre{white-space:pre-wrap}}"""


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


def _table_html(block: Table) -> str:
    """A table in a horizontal-scroll container: text columns left-aligned, numbers right,
    backticks in cells rendered as code."""
    kinds = [' class="text"' if is_text else "" for is_text in text_columns(block.frame)]
    head = "".join(f"<th{k}>{_inline_html(str(c))}</th>"
                   for c, k in zip(block.frame.columns, kinds, strict=True))
    rows = "".join("<tr>" + "".join(f"<td{k}>{_inline_html(str(v))}</td>"
                                    for v, k in zip(row, kinds, strict=True)) + "</tr>"
                   for row in block.frame.itertuples(index=False))
    return (f'<div class="table-wrap"><table><caption>{_inline_html(block.caption)} (<code>'
            f"{html.escape(block.csv)}</code>)</caption><thead><tr>{head}</tr></thead>"
            f"<tbody>{rows}</tbody></table></div>")


def to_html(blocks: list[Block], folder: Path, title: str) -> str:
    """The report as one self-contained HTML page; PNGs under ``folder`` are embedded."""
    body = []
    for block in blocks:
        if isinstance(block, Heading):
            body.append(f"<h{block.level}>{_inline_html(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            body.append(_paragraph_html(block.text))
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
