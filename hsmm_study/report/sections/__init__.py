"""The report's sections: one module per section, each ending with ``SECTION = Section(...)``.

A section's artefacts are ``fn(ctx: Context) -> list[Block]``: each reads the runs of its
experiment from ``ctx.runs`` and the tables they wrote (their names imported from the
experiment module), writes its figures (PNG + PDF, ``figures/``) and tables (CSV + Markdown,
``tables/``) under ``ctx.out_dir`` and returns the blocks that show them beside the
reference's number or finding. When the runs it needs are absent it returns a paragraph
saying which results are missing and the command that produces them; it never invents a
number. :func:`sections` finds every module of this package that defines ``SECTION`` (no list
to edit; :mod:`hsmm_study.registry`); :func:`register_section` adds one from elsewhere.
``analysis/`` holds one thin script per artefact (:func:`artefacts`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from hsmm_study.registry import Registry
from hsmm_study.report.context import Context, or_missing
from hsmm_study.report.document import Block

Artefact = Callable[[Context], list[Block]]


@dataclass(frozen=True)
class Section:
    """One section of the report: its ``title``, its place (``order``, ascending), the
    ``intro`` blocks before its artefacts (or a function of the context that returns them)
    and its ``artefacts`` (name -> function, in the order they are shown; the name is also
    that of its ``analysis/`` script)."""

    title: str
    order: int
    artefacts: Mapping[str, Artefact] = field(default_factory=dict)
    intro: Sequence[Block] | Callable[[Context], list[Block]] = ()

    def blocks(self, ctx: Context) -> list[Block]:
        """The intro, then every artefact's blocks (a missing table is named, not raised)."""
        intro = self.intro(ctx) if callable(self.intro) else list(self.intro)
        return [*intro, *(block for artefact in self.artefacts.values()
                          for block in or_missing(artefact)(ctx))]


def _check_artefact_names(section: Section, registered: dict) -> None:
    taken = {name: s.title for s in registered.values() for name in s.artefacts}
    clash = sorted(set(section.artefacts) & set(taken))
    if clash:
        raise ValueError(f"section {section.title!r}: artefact names {clash} belong to "
                         f"{sorted({taken[n] for n in clash})}")


#: The report's sections: every module of this package that assigns ``SECTION``.
SECTION_REGISTRY = Registry("report section", Section, __name__, "SECTION",
                            key=lambda section: section.title,
                            on_register=_check_artefact_names)


def register_section(section: Section) -> Section:
    """Add ``section`` to the report; returns it. The same section again is a no-op; another
    section of a registered title, or an artefact name another section has, a ``ValueError``."""
    SECTION_REGISTRY.all()  # the package's own first, so that a clash with one is caught
    return SECTION_REGISTRY.register(section)


def unregister_section(title: str) -> None:
    """Remove the section titled ``title`` (e.g. a test's); ``ValueError`` when unknown."""
    SECTION_REGISTRY.unregister(title)


def sections() -> list[Section]:
    """Every registered section in report order (the package's are found on the first call)."""
    return sorted(SECTION_REGISTRY.all().values(), key=lambda s: (s.order, s.title))


def artefacts() -> dict[str, Artefact]:
    """Artefact name -> function (a missing table is named, not raised), in report order."""
    return {name: or_missing(fn) for s in sections() for name, fn in s.artefacts.items()}
