"""Fixtures of the experiment tests: composed configs on tiny synthetic data."""

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from hsmm_study.config import CONF_DIR

#: Small enough for the whole folder to run in well under two minutes on one core.
TINY = [
    "dataset.n_demos_per_interaction=5",
    "model.n_iter=6",
    "repeats=2",
]


def compose_config(overrides, with_hydra: bool = False):
    """The composed config (as the CLI would build it) for ``overrides``."""
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return compose(config_name="config", overrides=list(overrides),
                           return_hydra_config=with_hydra)
    finally:
        GlobalHydra.instance().clear()


@pytest.fixture
def tiny_config():
    """``tiny_config("experiment=noise_test", ...)`` composes on the tiny synthetic data."""

    def make(*overrides):
        return compose_config([*TINY, *overrides])

    return make
