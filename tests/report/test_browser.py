"""The report as a reader sees it: ``report.html`` opened in headless Chromium at 1280 and
800 px wide, and printed to PDF (issue 20).

At each width no element may reach past the window unless a scroll container of its own
clips it (wide tables scroll inside ``.table-wrap``, never the page), and every image must
have loaded. Printed (the page's own ``@page`` rules), the PDF's text (``pdftotext -raw``)
must hold every table's whole header row and whole last row, so no column is cut off.

Needs Chromium and poppler's ``pdftotext``; skips naming what is missing, except when
``HSMM_STUDY_BROWSER=required`` (set by ``.ci/run``, which installs both), where it fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import unicodedata
from pathlib import Path

import pytest

from hsmm_study.report.build import REPORT_HTML
from hsmm_study.reproduction import REPO_ROOT
from tests.report.chromium import BrowserError, Chromium, find_browser

pytestmark = pytest.mark.slow

WIDTHS = (1280, 800)
COMMITTED_REPORT = REPO_ROOT / "reports" / REPORT_HTML

#: Elements that reach past the window and are not clipped by a scroll container.
OVERFLOWING = """(() => {
  const width = document.documentElement.clientWidth;
  const clipped = el => {
    for (let p = el.parentElement; p && p !== document.body; p = p.parentElement)
      if (getComputedStyle(p).overflowX !== 'visible') return true;
    return false;
  };
  const found = [];
  for (const el of document.body.querySelectorAll('*')) {
    const box = el.getBoundingClientRect();
    if (box.width === 0 && box.height === 0) continue;
    if ((box.right > width + 0.5 || box.left < -0.5) && !clipped(el))
      found.push(`<${el.tagName.toLowerCase()}> ${Math.round(box.left)}..` +
                 `${Math.round(box.right)} px: ${(el.innerText || el.alt || '').slice(0, 50)}`);
  }
  return {width, page: document.documentElement.scrollWidth, found};
})()"""

#: The alt text of every image that did not load or decode.
BROKEN_IMAGES = """Promise.all([...document.images].map(img =>
  (img.complete && img.naturalWidth > 0 ? img.decode() : Promise.reject())
    .then(() => null, () => img.alt || img.src.slice(0, 60))))
  .then(names => ({count: names.length, broken: names.filter(n => n !== null)}))"""

#: Per table: its caption (the report's tables sit in a figure), header cells and last
#: row's cells, as shown.
TABLES = """[...document.querySelectorAll('table')].map(t => {
  const rows = [...t.rows];
  const caption = t.caption || t.closest('figure')?.querySelector('figcaption');
  return {caption: caption ? caption.innerText.slice(0, 70) : '(no caption)',
          head: [...rows[0].cells].map(c => c.innerText),
          last: [...rows[rows.length - 1].cells].map(c => c.innerText)};
})"""


def _unavailable(reason: str):
    if os.environ.get("HSMM_STUDY_BROWSER") == "required":
        pytest.fail(f"{reason} (HSMM_STUDY_BROWSER=required: .ci/run installs chromium and "
                    "poppler-utils)")
    pytest.skip(f"{reason}; install Debian's chromium and poppler-utils to run it")


@pytest.fixture(scope="module")
def browser():
    executable = find_browser()
    if executable is None:
        _unavailable("no Chromium found on PATH (chromium, chromium-browser, google-chrome "
                     "or $CHROMIUM)")
    if shutil.which("pdftotext") is None:
        _unavailable("pdftotext (poppler-utils) not found on PATH")
    try:
        chromium = Chromium(executable)
    except BrowserError as exc:
        _unavailable(f"Chromium ({executable}) could not start: {exc}")
    with chromium:
        yield chromium


def _normalised(text: str) -> str:
    return re.sub(r"\s+", "", unicodedata.normalize("NFKC", text))


def screen_problems(browser: Chromium, page: Path, width: int) -> list[str]:
    """What is wrong with ``page`` shown ``width`` px wide: elements past the window, a
    page that scrolls sideways, images that did not load."""
    browser.open(page, width)
    layout = browser.evaluate(OVERFLOWING)
    images = browser.evaluate(BROKEN_IMAGES)
    problems = [f"past the {layout['width']} px window: {f}" for f in layout["found"]]
    if layout["page"] > layout["width"]:
        problems.append(f"the page is {layout['page']} px wide in a {layout['width']} px window")
    problems += [f"image not loaded: {name}" for name in images["broken"]]
    return problems


def print_problems(browser: Chromium, page: Path, tmp_path: Path) -> tuple[int, list[str]]:
    """The number of tables of ``page`` and those whose header row or last row is not
    whole in its PDF print."""
    browser.open(page, WIDTHS[0])
    tables = browser.evaluate(TABLES)
    pdf = tmp_path / "page.pdf"
    pdf.write_bytes(browser.print_pdf())
    text = _normalised(subprocess.run(["pdftotext", "-raw", str(pdf), "-"], check=True,
                                      capture_output=True, text=True).stdout)
    problems = []
    for table in tables:
        for part in ("head", "last"):
            if _normalised("".join(table[part])) not in text:
                problems.append(f"printed table {table['caption']!r}: its {part} row is cut "
                                f"(last cell {table[part][-1]!r})")
    return len(tables), problems


BROKEN_PAGE = """<!DOCTYPE html><html><head><style>@page{size:A4 portrait;margin:10mm}
.wrap{overflow-x:auto}td{white-space:nowrap}@media print{.wrap td{font-size:4pt}}</style>
</head><body>
<div style="width:1500px">wider than the window</div>
<div class="wrap"><table><tr><td>%s</td></tr></table></div>
<img alt="missing figure" src="data:image/png;base64,AAAA">
<table><tr>%s</tr><tr>%s</tr></table></body></html>"""


def test_the_checks_find_overflow_broken_images_and_cut_columns(browser, tmp_path):
    """The checks themselves: a page built to fail each of them does."""
    page = tmp_path / "broken.html"
    cells = "".join(f"<th>column_{i:02d}</th>" for i in range(40))
    values = "".join(f"<td>{i * 1000.5:.2f}</td>" for i in range(40))
    page.write_text(BROKEN_PAGE % ("x" * 120, cells, values), encoding="utf-8")
    problems = screen_problems(browser, page, 800)
    assert any("wider than the window" in p for p in problems), problems
    assert any("missing figure" in p for p in problems), problems
    assert not any("x" * 50 in p for p in problems), "a scrolled table is not an overflow"
    n_tables, cut = print_problems(browser, page, tmp_path)
    assert n_tables == 2
    assert any("head row is cut" in p and "column_39" in p for p in cut), cut
    assert not any("x" * 50 in p for p in cut), "the table that fits in print is whole"


def _report_problems(browser, page: Path, tmp_path: Path) -> list[str]:
    problems = [p for width in WIDTHS for p in screen_problems(browser, page, width)]
    n_tables, cut = print_problems(browser, page, tmp_path)
    assert n_tables > 0, f"{page} has no tables"
    return problems + cut


def test_the_committed_report_fits_the_screen_and_the_printer(browser, tmp_path):
    if not COMMITTED_REPORT.is_file():
        pytest.skip(f"{COMMITTED_REPORT.relative_to(REPO_ROOT)} is not in this checkout")
    assert _report_problems(browser, COMMITTED_REPORT, tmp_path) == []


def test_a_report_of_the_quick_reproduction_fits_the_screen_and_the_printer(
        browser, built, tmp_path):
    _, out, _ = built
    assert _report_problems(browser, out / REPORT_HTML, tmp_path) == []
