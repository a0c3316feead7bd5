"""Run the ``hsmm-study`` console script in this process (test-only): Hydra reads the real
``sys.argv``, so the arguments go there (``monkeypatch``), as they do from a shell.
:func:`composition_error` gives the lines the script prints for overrides that do not
compose, from one composition (a run of the script composes twice and sets up a job)."""

from __future__ import annotations

import logging
import sys

import pytest
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from hsmm_study.cli import error_lines, main


def run_cli(monkeypatch, capsys, *args: str) -> tuple[int, list[str]]:
    """``hsmm-study ARGS`` without the user's HYDRA_FULL_ERROR: (exit code, stderr lines)."""
    monkeypatch.setattr(sys, "argv", ["hsmm-study", *args])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    try:
        code = main()
    finally:
        GlobalHydra.instance().clear()  # Hydra leaves its global state set up
        for handler in set(root.handlers) - set(handlers):  # and its job's log handlers,
            handler.close()  # whose streams (pytest's captured ones) close after the test
        root.handlers[:], root.level = handlers, level
    return code, capsys.readouterr().err.splitlines()


def composition_error(*overrides: str) -> list[str]:
    """The stderr lines of ``hsmm-study OVERRIDES`` when they do not compose: the error
    Hydra's compose API raises for them, as the script words it (``cli.error_lines``)."""
    from tests.runs import compose_config

    with pytest.raises((HydraException, OmegaConfBaseException)) as caught:
        compose_config(list(overrides))
    return error_lines(caught.value)
