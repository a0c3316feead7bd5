"""The report's sections: one module per section, each ending with ``SECTION = Section(...)``.

A section's artefacts are ``fn(ctx: Context) -> list[Block]``: each reads the runs of its
experiment from ``ctx.runs`` and the tables they wrote (their names imported from the
experiment module), writes its figures (PNG + PDF, ``figures/``) and tables (CSV + Markdown,
``tables/``) under ``ctx.out_dir`` and returns the blocks that show them beside the
reference's number or finding. When the runs it needs are absent it returns a paragraph
saying which results are missing and the command that produces them; it never invents a
number. :func:`sections` finds every module of this package that defines ``SECTION`` (no list
to edit); :func:`register_section` adds one from elsewhere. ``analysis/`` holds one thin
script per artefact (:func:`artefacts`).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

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


_REGISTERED: dict[str, Section] = {}
_DISCOVERED = False


def register_section(section: Section) -> Section:
    """Add ``section`` to the report; returns it. The same section again is a no-op; another
    section of a registered title, or an artefact name another section has, a ``ValueError``."""
    if not isinstance(section, Section):
        raise TypeError(f"register_section expects a Section, found {type(section).__name__}")
    known = _REGISTERED.get(section.title)
    if known is not None and known != section:
        raise ValueError(f"a report section titled {section.title!r} is already registered")
    taken = {name: s.title for s in _REGISTERED.values() if s.title != section.title
             for name in s.artefacts}
    clash = sorted(set(section.artefacts) & set(taken))
    if clash:
        raise ValueError(f"section {section.title!r}: artefact names {clash} belong to "
                         f"{sorted({taken[n] for n in clash})}")
    _REGISTERED[section.title] = section
    return section


def unregister_section(title: str) -> None:
    """Remove the section titled ``title`` (e.g. a test's); ``ValueError`` when unknown."""
    if _REGISTERED.pop(title, None) is None:
        raise ValueError(f"no report section titled {title!r}; registered: {sorted(_REGISTERED)}")


def _discover() -> None:
    global _DISCOVERED
    if _DISCOVERED:
        return
    for info in pkgutil.iter_modules(__path__, f"{__name__}."):
        section = vars(importlib.import_module(info.name)).get("SECTION")
        if isinstance(section, Section):
            register_section(section)
    _DISCOVERED = True


def sections() -> list[Section]:
    """Every registered section in report order (the package's are found on the first call)."""
    _discover()
    return sorted(_REGISTERED.values(), key=lambda s: (s.order, s.title))


def artefacts() -> dict[str, Artefact]:
    """Artefact name -> function (a missing table is named, not raised), in report order."""
    return {name: or_missing(fn) for s in sections() for name, fn in s.artefacts.items()}
