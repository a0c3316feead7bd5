"""The one registry mechanism (hsmm_study.registry) on a package written by the test."""

import dataclasses
import sys

import pytest

from hsmm_study.registry import Registry


@dataclasses.dataclass(frozen=True)
class Thing:
    name: str


@pytest.fixture()
def plugins(tmp_path, monkeypatch):
    """A package ``plugins_pkg``: two modules with entries, one that must never be imported."""
    package = tmp_path / "plugins_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "alpha.py").write_text(
        "from tests.test_registry import Thing\nENTRY = Thing('alpha')\n")
    (package / "pair.py").write_text(
        "from tests.test_registry import Thing\nENTRY: tuple = (Thing('one'), Thing('two'))\n")
    (package / "heavy.py").write_text(
        "raise RuntimeError('heavy was imported')\n# ENTRY = 'only in a comment'\n")
    (package / "mentions.py").write_text("def f():\n    ENTRY = 1\n    return ENTRY\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "plugins_pkg"
    for name in [m for m in sys.modules if m.startswith("plugins_pkg")]:
        del sys.modules[name]


def test_finds_the_modules_that_assign_the_attribute_and_imports_no_other(plugins):
    registry = Registry("thing", Thing, plugins, "ENTRY")
    assert sorted(registry.all()) == ["alpha", "one", "two"]
    assert f"{plugins}.heavy" not in sys.modules
    assert f"{plugins}.mentions" not in sys.modules  # assigns ENTRY only inside a function


def test_a_look_up_imports_only_the_module_of_that_name(plugins):
    registry = Registry("thing", Thing, plugins, "ENTRY")
    assert registry.get("alpha") == Thing("alpha")
    assert f"{plugins}.pair" not in sys.modules
    assert registry.get("two") == Thing("two")  # not a module name: every module is looked in


def test_register_unregister_and_their_errors(plugins):
    seen = []
    registry = Registry("thing", Thing, plugins, "ENTRY",
                        on_register=lambda entry, registered: seen.append(sorted(registered)))
    assert registry.register(Thing("extra")) == Thing("extra")
    assert registry.register(Thing("extra")) == Thing("extra")  # the same entry: a no-op
    assert seen == [[]]
    with pytest.raises(TypeError, match="thing entries must be Thing objects, found str"):
        registry.register("extra")
    with pytest.raises(ValueError, match="unknown thing 'nope'; expected one of "
                                         r"\['alpha', 'extra', 'one', 'two'\]"):
        registry.get("nope")
    registry.unregister("extra")
    with pytest.raises(ValueError, match="no thing 'extra' is registered"):
        registry.unregister("extra")


def test_another_entry_under_a_registered_name_is_refused(plugins):
    @dataclasses.dataclass(frozen=True)
    class Other(Thing):
        extra: int = 1

    registry = Registry("thing", Thing, plugins, "ENTRY")
    registry.all()
    with pytest.raises(ValueError, match="thing 'alpha' is already registered"):
        registry.register(Other("alpha"))
