"""Read the report's Markdown tables back (test-only)."""

from __future__ import annotations

import re

import pandas as pd

from hsmm_study.report.document import CONSTANTS_PREFIX


def parse_markdown_tables(text: str) -> list[tuple[str | None, pd.DataFrame]]:
    """Every Markdown table in ``text`` as ``(csv link of its caption or None, cells)``.

    Cells stay text (``–`` for missing values); the CSV link is the one
    :func:`to_markdown` writes in the caption line above the table. Columns the caption
    lists as the same in every row (``Same in every row: `name` = value; ...``) are added
    back, after the shown ones, with their value in every row.
    """
    tables = []
    lines = text.splitlines()
    i = 0
    caption_link = re.compile(r"full precision: \[`([^`]+)`\]")
    while i < len(lines):
        if lines[i].startswith("| ") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            header = _split_row(lines[i])
            rows = []
            j = i + 2
            while j < len(lines) and lines[j].startswith("| "):
                rows.append(_split_row(lines[j]))
                j += 1
            link, constants = None, {}
            for back in range(i - 1, max(i - 3, -1), -1):
                match = caption_link.search(lines[back])
                if match:
                    link = match.group(1)
                    constants = caption_constants(lines[back])
                    break
            cells = pd.DataFrame(rows, columns=header)
            for name, value in constants.items():
                cells[name] = value
            tables.append((link, cells))
            i = j
        else:
            i += 1
    return tables


def _split_row(line: str) -> list[str]:
    cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
    return [c.strip().replace("\\|", "|") for c in cells]


def caption_constants(caption: str) -> dict[str, str]:
    """The ``{column: shown value}`` a table caption lists as the same in every row."""
    if CONSTANTS_PREFIX not in caption:
        return {}
    listed = caption.split(CONSTANTS_PREFIX, 1)[1]
    listed = re.sub(r"\* \(full precision: .*$", "", listed).strip()
    pairs = re.findall(r"`([^`]+)` = (.*?)(?=; `|$)", listed)
    return dict(pairs)
