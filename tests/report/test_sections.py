"""The report's sections: one module per experiment, found without a list to edit."""

from __future__ import annotations

import pytest

from hsmm_study.experiments.registry import experiments
from hsmm_study.report import sections as sections_package
from hsmm_study.report.document import Paragraph
from hsmm_study.report.sections import Section, artefacts, register_section, sections
from tests.report.test_report import SECTION_TITLES
from tests.test_architecture import PACKAGE

#: Experiments that feed no section of their own (the headline reruns three others).
NO_SECTION = {"headline"}


def test_the_sections_are_found_in_report_order():
    assert [s.title for s in sections()] == list(SECTION_TITLES[:-1])  # Reproducibility: build
    assert len({s.order for s in sections()}) == len(sections())


def test_every_experiment_has_its_section_module():
    modules = {p.stem for p in (PACKAGE / "report" / "sections").glob("*.py")}
    package = {n for n, e in experiments().items()
               if e.run.__module__ == f"hsmm_study.experiments.{n}"}
    assert package - NO_SECTION <= modules, sorted(package - NO_SECTION - modules)
    registered = {s.artefacts[n].__module__ for s in sections() for n in s.artefacts}
    assert {f"hsmm_study.report.sections.{n}" for n in package - NO_SECTION} <= registered


def test_every_artefact_has_its_analysis_script_name_once():
    names = [n for s in sections() for n in s.artefacts]
    assert len(names) == len(set(names)) and list(artefacts()) == names


def test_register_refuses_a_clash():
    first = sections()[0]
    assert register_section(first) is first
    with pytest.raises(ValueError, match="already registered"):
        register_section(Section(first.title, order=999))
    with pytest.raises(ValueError, match=r"artefact names \['key_results'\] belong to"):
        register_section(Section("Another", order=999,
                                 artefacts={"key_results": lambda ctx: []}))
    with pytest.raises(TypeError, match="must be Section objects"):
        register_section("Key results")
    with pytest.raises(ValueError, match="no report section 'Nope' is registered"):
        sections_package.unregister_section("Nope")


def test_a_section_shows_its_intro_then_its_artefacts(tmp_path):
    from hsmm_study.report.context import Context, MissingTable

    def broken(ctx):
        raise MissingTable("run x lacks table y.csv")

    section = Section("Probe", order=1, intro=(Paragraph("intro"),),
                      artefacts={"a": lambda ctx: [Paragraph("a")], "b": broken})
    blocks = section.blocks(Context(runs={}, out_dir=tmp_path))
    assert [b.text for b in blocks] == ["intro", "a", "**Missing:** run x lacks table y.csv."]
