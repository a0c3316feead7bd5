"""Fits on the real NuiSI trajectories (skipped when ../shared/data is absent)."""

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM as HmmlearnHMM

from hsmm_study.models import inference as inf
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM
from tests.conftest import shared_path

pytestmark = pytest.mark.shared_data


def _nuisi(label):
    data = np.load(shared_path("nuisi", "traj_data.npz"), allow_pickle=True)
    train = [np.asarray(x, float) for x, y in zip(data["train_data"], data["train_labels"],
                                                   strict=True) if int(y) == label]
    test = [np.asarray(x, float) for x, y in zip(data["test_data"], data["test_labels"],
                                                  strict=True) if int(y) == label]
    return train, test


@pytest.mark.parametrize("label", [0, 2])  # waving (has tracking glitches), rocket
def test_hsmm_on_nuisi_is_finite_monotone_and_filters(label):
    train, test = _nuisi(label)
    X, lengths = np.vstack(train), [len(x) for x in train]
    model = GaussianHSMM(6, n_iter=12, tol=-np.inf, reg=1e-4).fit(X, lengths)
    history = np.array(model.monitor_.history)
    assert np.all(np.isfinite(history))
    assert np.all(np.diff(history) >= -1e-9 * (1 + np.abs(history[:-1])))
    leader = model.params_.marginal(np.arange(9))
    log_b = inf.log_emission(leader, test[0][:, :9])
    batch = inf.filter_states(leader, log_b)
    state = inf.filter_init(leader)
    for row in log_b:
        state, probs, _ = inf.filter_step(leader, state, row)
    np.testing.assert_allclose(probs, batch.state_probs[-1], atol=1e-10)
    np.testing.assert_allclose(state.log_likelihood, batch.log_likelihood[-1], rtol=1e-12)
    assert np.all(np.isfinite(batch.state_probs))


def test_fitted_hmm_scores_like_hmmlearn_on_nuisi():
    train, test = _nuisi(1)
    X, lengths = np.vstack(train), [len(x) for x in train]
    params = GaussianHMM(5, n_iter=10, reg=1e-4).fit(X, lengths).params_
    ref = HmmlearnHMM(n_components=5, covariance_type="full", init_params="", params="")
    ref.startprob_, ref.transmat_ = params.initial_probs, params.transition_matrix
    ref.means_, ref.covars_ = params.means, params.covariances
    Xt, lt = np.vstack(test), [len(x) for x in test]
    ours = inf.score(params, inf.log_emission(params, Xt), lt)
    np.testing.assert_allclose(ours, ref.score(Xt, lt), rtol=1e-8)
