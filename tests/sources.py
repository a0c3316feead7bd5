"""The package's source files parsed once per test session (test-only): the architecture
and public-API checks read every module's syntax tree."""

from __future__ import annotations

import ast
import functools
from pathlib import Path


@functools.cache
def syntax_tree(path: Path) -> ast.Module:
    """The parsed source of ``path`` (a file no test writes twice)."""
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
