"""scikit-learn's estimator conventions: get_params/set_params, clone, repr; the public
imports of hsmm_study.models."""

import inspect

import numpy as np
import pytest

import hsmm_study.models as models
from hsmm_study.models import GaussianHMM, GaussianHSMM, HMMParams, HSMMParams
from tests.models.helpers import left_to_right_hsmm


def _init_names(cls) -> list[str]:
    return [n for n in inspect.signature(cls.__init__).parameters if n != "self"]


@pytest.mark.parametrize("cls", [GaussianHMM, GaussianHSMM])
def test_get_params_are_the_init_arguments(cls):
    model = cls(n_states=3, reg=1e-3, random_state=7)
    params = model.get_params()
    assert list(params) == _init_names(cls)
    assert params["n_states"] == 3 and params["reg"] == 1e-3 and params["random_state"] == 7
    rebuilt = cls(**params)
    assert rebuilt.get_params() == params


def test_set_params_sets_and_returns_self():
    model = GaussianHSMM(n_states=3)
    assert model.set_params(n_states=5, max_duration=20) is model
    assert model.n_states == 5 and model.max_duration == 20
    assert model.get_params(deep=False)["max_duration"] == 20


def test_set_params_with_an_unknown_name_names_it():
    model = GaussianHSMM(n_states=3)
    with pytest.raises(ValueError, match="no hyperparameter 'n_sates'"):
        model.set_params(n_states=4, n_sates=5)
    with pytest.raises(ValueError, match="'nope'"):
        GaussianHMM(2).set_params(nope__inner=1)


class _Tunable:
    """A hyperparameter object with its own parameters (deep get/set_params)."""

    def __init__(self, width=1):
        self.width = width

    def get_params(self, deep=True):
        return {"width": self.width}

    def set_params(self, **params):
        for key, value in params.items():
            setattr(self, key, value)
        return self


def test_nested_parameters_go_through_their_object():
    model = GaussianHSMM(n_states=2, duration_model=_Tunable(3))
    assert model.get_params()["duration_model__width"] == 3
    assert "duration_model__width" not in model.get_params(deep=False)
    model.set_params(duration_model__width=9)
    assert model.duration_model.width == 9
    with pytest.raises(ValueError, match="reg_scale"):
        model.set_params(reg_scale__x=1)  # a string has no parameters of its own


def test_repr_shows_the_non_default_hyperparameters():
    assert repr(GaussianHSMM(n_states=3, reg=1e-3)) == "GaussianHSMM(n_states=3, reg=0.001)"
    assert repr(GaussianHMM(4)) == "GaussianHMM(n_states=4)"
    assert repr(GaussianHSMM(2, censor_final_segment=False, duration_model="nonparametric")) == (
        "GaussianHSMM(n_states=2, duration_model='nonparametric', censor_final_segment=False)")
    shown = repr(GaussianHMM(2, reg_scale=np.array([1.0, 2.0])))
    assert shown.startswith("GaussianHMM(n_states=2, reg_scale=array([1., 2.])")


def test_sklearn_clone_gives_an_unfitted_copy_with_equal_params():
    base = pytest.importorskip("sklearn.base", reason="scikit-learn (test extra, via "
                               "hmmlearn) is not installed")
    model = GaussianHSMM(n_states=3, reg=1e-3)
    X = models.sample(left_to_right_hsmm(), 60, random_state=0).X
    model.fit(X, [30, 30])
    assert hasattr(model, "params_")
    copy = base.clone(model)
    assert copy is not model and type(copy) is GaussianHSMM
    assert copy.get_params() == model.get_params()
    assert not hasattr(copy, "params_") and not hasattr(copy, "monitor_")
    assert repr(copy) == "GaussianHSMM(n_states=3, reg=0.001)"


def test_the_public_names_import_from_the_package():
    assert models.GaussianHSMM is GaussianHSMM and models.HSMMParams is HSMMParams
    assert models.HMMParams is HMMParams
    for name in models.__all__:
        assert getattr(models, name) is not None, name
    from hsmm_study.models import inference

    assert models.filter_step is inference.filter_step
    with pytest.raises(AttributeError, match="no attribute 'GaussianHSSM'"):
        models.GaussianHSSM  # noqa: B018
