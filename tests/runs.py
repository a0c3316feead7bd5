"""Run one reproduction step in this process (test-only): the config composed as the CLI
does, then :func:`hsmm_study.experiments.jobs.run_job` (results, manifest, figures)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from hsmm_study.config import CONF_DIR
from hsmm_study.experiments.jobs import run_job
from hsmm_study.reproduction import REPO_ROOT, Step


@contextmanager
def hydra_context() -> Iterator[None]:
    """Hydra's compose API on the package's ``conf`` folder, cleared on both sides. The
    schemas are in the ConfigStore already: ``hsmm_study.config`` stores them on import
    (about 16 ms each time; nothing removes them)."""
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            yield
    finally:
        GlobalHydra.instance().clear()


def compose_configs(override_lists, with_hydra: bool = False) -> list:
    """The composed config (as the CLI builds it) of each list of overrides, composed in one
    Hydra context."""
    with hydra_context():
        return [compose(config_name="config", overrides=list(overrides),
                        return_hydra_config=with_hydra) for overrides in override_lists]


def compose_config(overrides, with_hydra: bool = False):
    """The composed config (as the CLI builds it) for ``overrides``."""
    return compose_configs([overrides], with_hydra)[0]


def run_step_inprocess(step: Step, folder: Path) -> int:
    """Run ``step`` into ``folder`` in this process, from the repository root; returns 0."""
    cfg = compose_config(step.overrides)
    cwd = Path.cwd()
    os.chdir(REPO_ROOT)
    try:
        run_job(cfg, folder.resolve())
    finally:
        os.chdir(cwd)
    return 0
