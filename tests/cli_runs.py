"""Run the ``hsmm-study`` console script in this process (test-only): Hydra reads the real
``sys.argv``, so the arguments go there (``monkeypatch``), as they do from a shell."""

from __future__ import annotations

import sys

from hydra.core.global_hydra import GlobalHydra

from hsmm_study.cli import main


def run_cli(monkeypatch, capsys, *args: str) -> tuple[int, list[str]]:
    """``hsmm-study ARGS`` without the user's HYDRA_FULL_ERROR: (exit code, stderr lines)."""
    monkeypatch.setattr(sys, "argv", ["hsmm-study", *args])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    try:
        code = main()
    finally:
        GlobalHydra.instance().clear()  # Hydra leaves its global state set up
    return code, capsys.readouterr().err.splitlines()
