"""Fits on the real NuiSI trajectories (skipped when ../shared/data is absent)."""

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM as HmmlearnHMM

from hsmm_study.models import inference as inf
from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM
from tests.conftest import shared_path

pytestmark = [pytest.mark.shared_data, pytest.mark.slow]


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
    ok = np.diff(history) >= -1e-10 * np.abs(history[:-1])
    # the first iteration after a max_duration growth scores a different model
    ok[np.asarray(model.monitor_.growth_iterations, dtype=int) - 1] = True
    assert np.all(ok)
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


def _fitted(kind, label, reg):
    """A 6-state model of one interaction at absolute ``reg`` (the issue's measurement:
    small absolute reg makes the wrong-class sequences far from the model)."""
    train, _ = _nuisi(label)
    X, lengths = np.vstack(train), [len(x) for x in train]
    cls = GaussianHSMM if kind == "hsmm" else GaussianHMM
    return cls(6, reg=reg, reg_scale="absolute").fit(X, lengths).params_


def _test_demo(index):
    data = np.load(shared_path("nuisi", "traj_data.npz"), allow_pickle=True)
    return np.asarray(data["test_data"][index], float)


def _check_wrong_class(params, x, kind, prefixes):
    """Score, posteriors and the leader filter (offline and online) on one wrong-class
    demo against the pure-numpy log-space reference, to 1e-9."""
    from tests.models import oracles

    reference = oracles.hsmm_oracle if kind == "hsmm" else oracles.hmm_oracle
    one = (np.array([0]), np.array([len(x)]))
    log_b = inf.log_emission(params, x)
    ll, gamma = reference(params, log_b, *one)[:2]
    post = inf.posteriors(params, log_b)
    np.testing.assert_allclose(inf.score(params, log_b), ll[0], rtol=1e-9)
    np.testing.assert_allclose(post.log_likelihood, ll, rtol=1e-9)
    # the reference forms exp(log alpha + log beta - log L) from unscaled logs; at
    # |log L| ~ 6.5e5 their rounding moves its rows off 1 by up to 3e-9, the same factor
    # for a whole row, so its rows are normalised before comparing (ours sum to 1 to 1e-10)
    np.testing.assert_allclose(post.state_probs.sum(axis=1), 1.0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(post.state_probs, gamma / gamma.sum(axis=1, keepdims=True),
                               rtol=0, atol=1e-9)
    # the leader filter the classifiers use, log p(o_1..t) and p(s_t | o_1..t) at a few
    # t (the censored smoother's last row is the filter)
    leader = params.marginal(np.arange(9))
    lb = inf.log_emission(leader, x[:, :9])
    filt = inf.filter_states(leader, lb)
    state = inf.filter_init(leader)
    for t, row in enumerate(lb):
        state, probs, _ = inf.filter_step(leader, state, row)
        if t + 1 in prefixes:
            ll, gamma = reference(leader, lb[: t + 1], np.array([0]), np.array([t + 1]))[:2]
            np.testing.assert_allclose(filt.log_likelihood[t], ll[0], rtol=1e-9)
            np.testing.assert_allclose(state.log_likelihood, ll[0], rtol=1e-9)
            last = gamma[-1] / gamma[-1].sum()
            np.testing.assert_allclose(filt.state_probs[t], last, rtol=0, atol=1e-9)
            np.testing.assert_allclose(probs, last, rtol=0, atol=1e-9)


@pytest.mark.parametrize("label, reg, demo, prefixes", [
    (3, 1e-6, 6, (100, 131, 160)),  # parachute model, rocket demo: the scaled filter was
    (1, 1e-4, 9, (290,)),           # 8.5 % off from t=131; handshake model, parachute
])                                  # demo: the scaled score was 5e-6 relative off
def test_wrong_class_cases_the_scaled_pass_got_wrong(label, reg, demo, prefixes):
    params = _fitted("hsmm", label, reg)
    _check_wrong_class(params, _test_demo(demo), "hsmm", prefixes)


@pytest.mark.slow
@pytest.mark.parametrize("reg", [1e-8, 1e-6, 1e-4, 1e-2])
@pytest.mark.parametrize("kind", ["hsmm", "hmm"])
def test_wrong_class_scores_and_leader_filter_match_log_space_reference(kind, reg):
    # handshake and parachute models; waving, rocket and parachute/handshake test demos
    for label, demos in ((1, (0, 6, 9)), (3, (0, 3, 6))):
        params = _fitted(kind, label, reg)
        for demo in demos:
            x = _test_demo(demo)
            _check_wrong_class(params, x, kind, (len(x) // 2, len(x)))
