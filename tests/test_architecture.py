"""The package's imports run one way (``docs/DEVELOPING.md``, "Floors").

Every import of every module is read from its source (also those inside functions and
under ``TYPE_CHECKING``), so no lazy import can hide a dependency that breaks the order.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

from tests.sources import syntax_tree

PACKAGE = Path(__file__).resolve().parents[1] / "hsmm_study"

#: Floor of each top-level part of the package, lowest first. A part may import parts on
#: its own floor's lower floors only; parts that share a floor do not import each other.
FLOORS = (
    ("results", "config_rules", "registry", "lazy"),
    ("plotting",),
    ("models",),
    ("data",),
    ("interaction",),
    ("sim", "study"),
    ("config",),
    ("experiments",),
    ("reproduction",),
    ("report",),
    ("cli",),
)
FLOOR = {part: level for level, parts in enumerate(FLOORS) for part in parts}


def _part(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "hsmm_study" and len(parts) > 1 else None


def _module_name(path: Path) -> str:
    """The dotted module name of ``path``, from its last ``hsmm_study`` folder on."""
    parts = list(path.with_suffix("").parts)
    parts = parts[len(parts) - 1 - parts[::-1].index("hsmm_study"):]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported module) of every import in ``path``, relative ones resolved."""
    tree = syntax_tree(path)
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            # ``from hsmm_study import config`` imports the part ``config``
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names
                      if module == "hsmm_study"]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant | ast.JoinedStr)):
            first = node.args[0]
            if isinstance(first, ast.Constant):
                text = str(first.value)
            else:  # an f-string: its constant start names the part, if it gets that far
                prefix = []
                for value in first.values:
                    if not isinstance(value, ast.Constant):
                        break
                    prefix.append(str(value.value))
                text = "".join(prefix)
            parts = text.split(".")
            if len(parts) > 2 or (len(parts) == 2 and parts[1]):
                found.append((node.lineno, text.rstrip(".")))
    return found


def package_edges(package: Path | None = None) -> list[tuple[str, str, str, int]]:
    """(importing part, imported part, file, line) for every import between parts of
    ``package`` (the installed package's source by default, read once)."""
    if package is None:
        return list(_edges_of(PACKAGE))
    return list(_edges_of.__wrapped__(package))


@functools.lru_cache(maxsize=1)
def _edges_of(package: Path) -> tuple[tuple[str, str, str, int], ...]:
    edges = []
    for path in sorted(package.rglob("*.py")):
        source = _part(_module_name(path))
        if source is None:
            continue
        for line, module in _imports(path):
            target = _part(module)
            if target is not None and target != source:
                edges.append((source, target, str(path.relative_to(package.parent)), line))
    return tuple(edges)


def test_every_part_of_the_package_has_a_floor():
    parts = {_part(_module_name(p)) for p in PACKAGE.rglob("*.py")} - {None}
    assert parts == set(FLOOR), f"parts without a floor: {sorted(parts - set(FLOOR))}"


def test_imports_run_down_the_floors_only():
    wrong = [f"{file}:{line}: {source} imports {target}"
             for source, target, file, line in package_edges()
             if FLOOR[target] >= FLOOR[source]]
    assert not wrong, "imports against the data flow:\n" + "\n".join(wrong)


def test_no_import_cycle_between_parts():
    graph: dict[str, set[str]] = {}
    for source, target, _, _ in package_edges():
        graph.setdefault(source, set()).add(target)

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(n == goal or (n not in seen and reaches(n, goal, seen | {n}))
                   for n in graph.get(start, ()))

    cycles = sorted(p for p in graph if reaches(p, p, {p}))
    assert not cycles, f"parts on an import cycle: {cycles}"


@pytest.mark.parametrize(("part", "forbidden"), [
    ("models", set(FLOOR) - {"models", "lazy"}),  # lazy: a PEP 562 helper, no package import
    ("report", {"cli"}),
    ("reproduction", {"cli", "report"}),
    ("plotting", set(FLOOR) - {"plotting", "results"}),
    ("results", set(FLOOR) - {"results"}),
])
def test_named_rules_of_the_design(part, forbidden):
    bad = [f"{file}:{line}: imports {target}" for source, target, file, line in package_edges()
           if source == part and target in forbidden]
    assert not bad, "\n".join(bad)


def test_the_checker_sees_imports_inside_functions(tmp_path):
    """The reader finds a function-level import (so the rules above can fail)."""
    module = tmp_path / "hsmm_study" / "models" / "probe.py"
    module.parent.mkdir(parents=True)
    module.write_text("def f():\n    from hsmm_study.report import build\n", encoding="utf-8")
    edges = package_edges(tmp_path / "hsmm_study")
    assert ("models", "report", "hsmm_study/models/probe.py", 2) in edges


def _names_imported_from_experiments(path: Path) -> list[tuple[int, str]]:
    """(line, name) of every name a module imports from ``hsmm_study.experiments``."""
    tree = syntax_tree(path)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                "hsmm_study.experiments"):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names
                      if alias.name.startswith("hsmm_study.experiments")]
    return found


def test_the_report_reads_what_experiments_declare_and_runs_none():
    """The report imports the names of the files experiments write (UPPER_CASE constants)
    and the registry's lookups, never an experiment's functions: it reads files only."""
    allowed = {"experiment", "experiments", "Experiment"}
    bad = [f"{path.relative_to(PACKAGE.parent)}:{line}: imports {name}"
           for path in sorted((PACKAGE / "report").rglob("*.py"))
           for line, name in _names_imported_from_experiments(path)
           if not (name.isupper() or name in allowed)]
    assert not bad, "\n".join(bad)


def test_the_declared_names_rule_can_fail(tmp_path):
    module = tmp_path / "probe.py"
    module.write_text("from hsmm_study.experiments.model_comparison import run, FIGURE\n"
                      "import hsmm_study.experiments.jobs\n", encoding="utf-8")
    names = [name for _, name in _names_imported_from_experiments(module)]
    assert names == ["run", "FIGURE", "hsmm_study.experiments.jobs"]
    assert [n for n in names if not n.isupper()] == ["run", "hsmm_study.experiments.jobs"]
