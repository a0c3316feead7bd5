"""Run the ``hsmm-study`` console script in this process (test-only): Hydra reads the real
``sys.argv``, so the arguments go there (``monkeypatch``), as they do from a shell."""

from __future__ import annotations

import logging
import sys

from hydra.core.global_hydra import GlobalHydra

from hsmm_study.cli import main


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
