"""The public imports of hsmm_study.interaction (what a notebook needs)."""

import subprocess
import sys

import pytest

import hsmm_study.interaction as interaction
from hsmm_study.interaction import (
    StreamingPredictor,
    classification,
    classify,
    fit_model,
    fitting,
    log_likelihood_classifier,
    majority_vote,
    predict_follower,
    prediction,
)


def test_exports_are_the_modules_functions():
    assert predict_follower is prediction.predict_follower
    assert StreamingPredictor is prediction.StreamingPredictor
    assert classify is classification.classify
    assert majority_vote is classification.majority_vote
    assert log_likelihood_classifier is classification.log_likelihood_classifier
    assert fit_model is fitting.fit_model
    for name in interaction.__all__:
        assert getattr(interaction, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'clasify'"):
        interaction.clasify  # noqa: B018


def test_the_constants_do_not_import_the_numerics():
    # the config schemas import CLASSIFIERS and the models' constants: that must not load
    # numba (the lazy exports load their module on first use only)
    code = ("import sys; from hsmm_study.interaction import CLASSIFIERS; "
            "from hsmm_study.models import REG_SCALES; "
            "print('numba' in sys.modules, 'hsmm_study.models.hsmm' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "False"]
