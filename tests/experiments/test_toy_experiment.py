"""The recipe of docs/DEVELOPING.md ("Adding an experiment"), followed by a toy experiment.

Only the recipe's public means: the experiment's module (here this test: its schema, its
``run`` and its ``EXPERIMENT`` entry, given to ``register_experiment``), its YAML in a config
folder that Hydra finds through ``hydra.searchpath``, and its report section (registered
with ``register_section``). Nothing of the package is edited.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose

from hsmm_study.config_rules import rule
from hsmm_study.experiments.jobs import run_job
from hsmm_study.experiments.registry import (
    Experiment,
    experiment,
    register_experiment,
    unregister_experiment,
)
from hsmm_study.report.build import REPORT_MD, build_report
from hsmm_study.report.context import Context, run_table
from hsmm_study.report.document import Block, Paragraph
from hsmm_study.report.sections import Section, register_section, unregister_section
from hsmm_study.results import RESULT_COLUMNS, RESULTS_FILE, atomic_write_csv
from tests.report.markdown import parse_markdown_tables
from tests.runs import hydra_context

# -- the experiment module -----------------------------------------------------------------

#: The table the toy writes: one row per k with its square.
SQUARES_TABLE = "squares.csv"


@dataclass
class ToyConfig:
    name: str = "toy"
    n: int = rule(3, at_least=1)


def run(cfg, output_dir: Path) -> pd.DataFrame:
    """Squares of 0..n-1: a table in the run's folder and one result row per square."""
    squares = pd.DataFrame({"k": range(cfg.experiment.n)})
    squares["square"] = squares["k"] ** 2
    atomic_write_csv(squares, Path(output_dir) / SQUARES_TABLE)
    return pd.DataFrame({"run_id": "toy", "seed": cfg.seed, "dataset": "none",
                         "interaction": "none", "metric": "square",
                         "value": squares["square"].astype(float)})[list(RESULT_COLUMNS)]


EXPERIMENT = Experiment(name="toy", schema=ToyConfig, run=run, tables=(SQUARES_TABLE,))

# -- its YAML ----------------------------------------------------------------------------------

TOY_YAML = """# @package _global_
# The toy experiment (keys: ToyConfig of tests/experiments/test_toy_experiment.py).
defaults:
  - /schema/experiment/toy@experiment

experiment:
  n: 4
"""

# -- its report section --------------------------------------------------------------------


def squares(ctx: Context) -> list[Block]:
    """The toy's table, or which run is missing."""
    runs = ctx.runs_of("toy")
    if not runs:
        return [ctx.missing("toy", "the squares")]
    return [ctx.table(run_table(runs, SQUARES_TABLE), "toy_squares", "Squares of the toy")]


SECTION = Section("Toy squares", order=115, artefacts={"toy_squares": squares},
                  intro=(Paragraph("The toy experiment of the recipe."),))


@pytest.fixture
def toy(tmp_path):
    """The toy registered (and removed afterwards) with its YAML in a config folder."""
    conf = tmp_path / "conf" / "experiment"
    conf.mkdir(parents=True)
    (conf / "toy.yaml").write_text(TOY_YAML, encoding="utf-8")
    register_experiment(EXPERIMENT)
    register_section(SECTION)
    try:
        yield tmp_path / "conf"
    finally:
        unregister_section(SECTION.title)
        unregister_experiment(EXPERIMENT.name)


def _compose(searchpath: Path, overrides: list[str]):
    with hydra_context():
        return compose(config_name="config", overrides=[
            *overrides, f"hydra.searchpath=[file://{searchpath.as_posix()}]"])


def test_the_toy_runs_and_its_section_shows_its_table(toy, tmp_path):
    cfg = _compose(toy, ["experiment=toy"])
    assert cfg.experiment._metadata.object_type is ToyConfig and cfg.experiment.n == 4
    assert experiment("toy") is EXPERIMENT

    folder = tmp_path / "results" / "toy"
    results = run_job(cfg, folder)
    assert results["value"].tolist() == [0.0, 1.0, 4.0, 9.0]
    assert (folder / RESULTS_FILE).is_file()
    written = pd.read_csv(folder / SQUARES_TABLE)

    out = tmp_path / "report"
    build_report(tmp_path / "results", out)
    markdown = (out / REPORT_MD).read_text(encoding="utf-8")
    headings = [line for line in markdown.splitlines() if line.startswith("## ")]
    assert headings.index("## Toy squares") == headings.index("## User study") + 1
    section = markdown.split("## Toy squares", 1)[1].split("\n## ", 1)[0]
    assert "The toy experiment of the recipe." in section
    [(link, shown)] = parse_markdown_tables(section)
    assert link == "tables/toy_squares.csv"
    assert shown["square"].astype(float).tolist() == written["square"].astype(float).tolist()
    assert pd.read_csv(out / "tables" / "toy_squares.csv").equals(written)


def test_a_misspelt_toy_key_fails_at_composition(toy):
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException):
        _compose(toy, ["experiment=toy", "experiment.m=2"])


def test_without_the_toy_the_report_has_no_toy_section(tmp_path):
    (tmp_path / "results").mkdir()
    build_report(tmp_path / "results", tmp_path / "report")
    assert "## Toy squares" not in (tmp_path / "report" / REPORT_MD).read_text(encoding="utf-8")
