"""The one registry mechanism behind the dataset, experiment and report-section registries.

A :class:`Registry` holds entries of one type by name. The package's own entries are found
in the modules of one package: a module that assigns ``ATTRIBUTE = ...`` at its top level
(one entry, or a tuple of entries) is imported and registered on the first look-up, and no
other module is imported (its source is read, not run, so a heavy module without entries
costs nothing). Plugins and tests add entries with :meth:`Registry.register`.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import importlib.util
import pkgutil
from collections.abc import Callable
from pathlib import Path
from typing import Any, Generic, TypeVar

Entry = TypeVar("Entry")


def _assigns(source: str, attribute: str) -> bool:
    """True when ``source`` assigns ``attribute`` at its top level."""
    for node in ast.parse(source).body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == attribute for t in targets):
            return True
    return False


def check_named_entry(kind: str, name: Any, schema: Any, callables: dict[str, Any]) -> None:
    """The checks every named entry shares: ``name`` an identifier, ``schema`` a dataclass,
    each of ``callables`` (what -> value; None allowed only when not required) callable."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{kind} name must be an identifier, found {name!r}")
    if not (isinstance(schema, type) and dataclasses.is_dataclass(schema)):
        raise TypeError(f"{kind} {name!r}: schema must be a dataclass, found {schema!r}")
    for what, (value, required) in callables.items():
        if not (callable(value) or (value is None and not required)):
            raise TypeError(f"{kind} {name!r}: {what} must be callable, found {value!r}")


@dataclasses.dataclass
class Registry(Generic[Entry]):
    """Entries of ``entry_type`` by ``key(entry)``, found in ``package``'s modules that assign
    ``attribute``; ``on_register(entry, registered)`` checks an entry against the registered
    ones or stores what it needs (e.g. its config schema) before it is added."""

    kind: str
    entry_type: type
    package: str
    attribute: str
    key: Callable[[Any], str] = lambda entry: entry.name
    on_register: Callable[[Any, dict], None] | None = None
    _entries: dict[str, Any] = dataclasses.field(default_factory=dict, init=False, repr=False)
    #: the package's modules that define entries (found on first use)
    _modules: list[str] | None = dataclasses.field(default=None, init=False, repr=False)
    _imported: set[str] = dataclasses.field(default_factory=set, init=False, repr=False)

    def register(self, entry: Entry) -> Entry:
        """Add ``entry``; returns it. The same entry again is a no-op; another entry under a
        registered name is a ``ValueError``."""
        if not isinstance(entry, self.entry_type):
            raise TypeError(f"{self.kind} entries must be {self.entry_type.__name__} objects, "
                            f"found {type(entry).__name__}")
        name = self.key(entry)
        known = self._entries.get(name)
        if known is not None:
            if known == entry:
                return entry
            raise ValueError(f"{self.kind} {name!r} is already registered, by another entry")
        if self.on_register is not None:
            self.on_register(entry, dict(self._entries))
        self._entries[name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove entry ``name`` (e.g. a test's); ``ValueError`` when none is registered."""
        if self._entries.pop(name, None) is None:
            raise ValueError(f"no {self.kind} {name!r} is registered; registered: "
                             f"{sorted(self._entries)}")

    def _defining_modules(self) -> list[str]:
        if self._modules is None:
            package = importlib.import_module(self.package)
            self._modules = []
            for info in pkgutil.iter_modules(package.__path__, f"{self.package}."):
                spec = importlib.util.find_spec(info.name)
                origin = Path(spec.origin) if spec and spec.origin else None
                if (origin is not None and origin.suffix == ".py"
                        and _assigns(origin.read_text(encoding="utf-8"), self.attribute)):
                    self._modules.append(info.name)
        return self._modules

    def _import(self, module_name: str) -> None:
        if module_name in self._imported:
            return
        value = getattr(importlib.import_module(module_name), self.attribute)
        for entry in value if isinstance(value, tuple) else (value,):
            self.register(entry)
        self._imported.add(module_name)

    def all(self) -> dict[str, Entry]:
        """Every entry by name (the package's are imported on the first call)."""
        for module_name in self._defining_modules():
            self._import(module_name)
        return dict(self._entries)

    def get(self, name: Any) -> Entry:
        """Entry ``name``; ``ValueError`` naming the registered ones. The package's module of
        that name, when it defines entries, is imported first, so that one look-up does not
        import every module."""
        if name not in self._entries:
            module_name = f"{self.package}.{name}"
            if isinstance(name, str) and module_name in self._defining_modules():
                self._import(module_name)
        if name not in self._entries:
            known = self.all()
            if name not in known:
                raise ValueError(f"unknown {self.kind} {name!r}; expected one of "
                                 f"{sorted(known)}")
        return self._entries[name]
