"""A tidy file in millimetres: every axis, column header and quantity of its runs and of the
report built from them says mm² (and mm), never the m² of the shipped metric datasets."""

from __future__ import annotations

import re

import pytest

from hsmm_study.data import generate_synthetic
from hsmm_study.data.tidy import to_tidy_frame
from hsmm_study.experiments.jobs import run_job
from hsmm_study.plotting import style
from hsmm_study.report.build import REPORT_MD, build_report
from tests.report.markdown import parse_markdown_tables
from tests.runs import compose_configs

#: The experiments whose numbers carry the follower's unit, with tiny settings.
EXPERIMENTS = {
    "model_comparison": ["experiment.approaches=[hsmm,hmm]"],
    "noise_test": [],
    "regularisation": ["experiment.regs=[0.01,0.0001]"],
    "model_inspection": ["experiment.interaction=handshake"],
}
#: A metre unit where the runs' unit is mm (not preceded by a letter such as the m of mm).
METRES = re.compile(r"(?<![A-Za-zµ])m(²|/frame|/step²|/s)|\(m\)")


def _paper_sentence(text: str) -> bool:
    """The paper's own absolute reg was in metres: sentences about it may say m²."""
    return "paper" in text


@pytest.fixture(scope="module")
def millimetre_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("mm")
    frame = to_tidy_frame(generate_synthetic(6, random_state=5))
    positions = [c for c in frame.columns if c.startswith(("leader_", "follower_"))]
    frame[positions] *= 1000.0  # metres to millimetres
    path = root / "recordings_mm.csv"
    frame.to_csv(path, index=False)
    leader = [c for c in positions if c.startswith("leader_")]
    follower = [c for c in positions if c.startswith("follower_")]
    base = ["dataset=tidy", f"dataset.path={path}", f"dataset.leader=[{','.join(leader)}]",
            f"dataset.follower=[{','.join(follower)}]", "dataset.rate_hz=30",
            "dataset.units=mm", "repeats=2", "model.n_iter=4"]
    overrides = [[f"experiment={name}", *base, *extra] for name, extra in EXPERIMENTS.items()]
    results = root / "results"
    for name, cfg in zip(EXPERIMENTS, compose_configs(overrides), strict=True):
        run_job(cfg, results / name)
    out = root / "report"
    build_report(results, out)
    return results, out


@pytest.mark.slow
def test_the_runs_figures_label_mm_squared(millimetre_report):
    results, _ = millimetre_report
    labels = [label for png in sorted(results.glob("*/*.png"))
              for label in style.png_figure_facts(png).axis_labels]
    assert any("MSE (mm²)" in label for label in labels), labels
    assert any("(mm)" in label for label in labels), labels
    assert [label for label in labels if METRES.search(label)] == []


@pytest.mark.slow
def test_the_reports_figures_tables_and_sentences_say_mm(millimetre_report):
    _, out = millimetre_report
    labels = [label for png in sorted((out / "figures").glob("*.png"))
              for label in style.png_figure_facts(png).axis_labels]
    assert any("MSE (mm²)" in label for label in labels), labels
    assert [label for label in labels if METRES.search(label)] == []
    text = (out / REPORT_MD).read_text(encoding="utf-8")
    assert "mm²" in text
    wrong = [line for line in text.splitlines()
             if METRES.search(line) and not _paper_sentence(line)]
    assert wrong == []
    headers = [str(c) for _, table in parse_markdown_tables(text) for c in table.columns]
    assert headers and [h for h in headers if METRES.search(h)] == []
