"""Where a test session's numba compilation goes (test-only): with ``HSMM_COMPILE_REPORT=1``
set, ``tests/conftest.py`` registers :class:`CompileReport`, which prints at the end each
kernel signature compiled in the session, its CPU seconds and the test that compiled it
first. A signature loaded from numba's disk cache is not compiled and not listed."""

from __future__ import annotations

import time

import pytest
from numba.core import event

_COMPILE = "numba:compile"


class _Listener(event.Listener):
    """CPU seconds of each outermost ``numba:compile`` event (the callees it compiles are
    counted in it)."""

    def __init__(self, report: CompileReport):
        self.report = report
        self.started: list[float] = []

    def on_start(self, ev: event.Event) -> None:
        self.started.append(time.process_time())

    def on_end(self, ev: event.Event) -> None:
        seconds = time.process_time() - self.started.pop()
        if not self.started:  # an outermost compile
            func = getattr(ev.data.get("dispatcher"), "py_func", None)
            name = f"{func.__module__}.{func.__qualname__}" if func else str(ev.data)
            self.report.compiled.append((seconds, name, self.report.test))


class CompileReport:
    """A pytest plugin: the compiled signatures, their CPU seconds and the first test."""

    def __init__(self):
        self.compiled: list[tuple[float, str, str]] = []
        self.test = "(collection)"
        event.register(_COMPILE, _Listener(self))

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_protocol(self, item):
        self.test = item.nodeid
        return (yield)

    def pytest_terminal_summary(self, terminalreporter) -> None:
        total = sum(seconds for seconds, _, _ in self.compiled)
        terminalreporter.section("numba compilation")
        terminalreporter.write_line(
            f"{len(self.compiled)} kernel signatures compiled in {total:.1f} s CPU")
        for seconds, name, test in sorted(self.compiled, reverse=True):
            terminalreporter.write_line(f"{seconds:6.2f} s  {name}  <- {test}")
