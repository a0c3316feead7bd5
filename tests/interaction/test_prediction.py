"""GMR prediction: closed forms, brute force, streaming == offline, validation, a real fit."""

import numpy as np
import pytest

from hsmm_study.interaction.prediction import (
    FollowerPrediction,
    StreamingPredictor,
    mix_conditionals,
    predict_follower,
)
from hsmm_study.models import gaussian
from hsmm_study.models.params import HMMParams, HSMMParams
from tests.interaction.helpers import (
    brute_force_filter,
    brute_force_gmr,
    random_hmm,
    random_hsmm,
    random_spd,
)

LEADER, FOLLOWER = [0, 2, 3], [1, 4]


def test_single_state_equals_joint_gaussian_conditional(rng):
    cov = random_spd(5, rng)
    mu = rng.normal(size=5)
    params = HMMParams(np.ones(1), np.ones((1, 1)), mu[None], cov[None])
    leader = rng.normal(size=(7, 3))
    pred = predict_follower(params, leader, LEADER, FOLLOWER)
    s_ll = cov[np.ix_(LEADER, LEADER)]
    s_fl = cov[np.ix_(FOLLOWER, LEADER)]
    expected_mean = mu[FOLLOWER] + np.linalg.solve(s_ll, (leader - mu[LEADER]).T).T @ s_fl.T
    expected_cov = cov[np.ix_(FOLLOWER, FOLLOWER)] - s_fl @ np.linalg.solve(s_ll, s_fl.T)
    assert isinstance(pred, FollowerPrediction)
    np.testing.assert_allclose(pred.mean, expected_mean, atol=1e-12)
    np.testing.assert_allclose(
        pred.covariance, np.broadcast_to(expected_cov, (7, 2, 2)), atol=1e-12
    )
    np.testing.assert_allclose(pred.state_probs, np.ones((7, 1)), atol=1e-12)


def test_mixture_equals_brute_force_for_given_weights(rng):
    params = random_hmm(3, 5, rng)
    leader = rng.normal(size=(6, 3))
    weights = rng.dirichlet(np.ones(3), size=6)
    cond = gaussian.condition(params.means, params.covariances, LEADER, FOLLOWER)
    mean, cov = mix_conditionals(weights, leader, cond)
    expected_mean, expected_cov = brute_force_gmr(params, leader, weights, LEADER, FOLLOWER)
    np.testing.assert_allclose(mean, expected_mean, atol=1e-10)
    np.testing.assert_allclose(cov, expected_cov, atol=1e-10)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
@pytest.mark.parametrize("n_states", [2, 3])
def test_prediction_equals_path_enumeration(kind, n_states, rng):
    if kind == "hmm":
        params = random_hmm(n_states, 5, rng)
    else:
        params = random_hsmm(n_states, 5, max_duration=3, rng=rng)
    leader = params.means[rng.integers(n_states, size=5)][:, LEADER] + rng.normal(size=(5, 3))
    pred = predict_follower(params, leader, LEADER, FOLLOWER)
    probs, _ = brute_force_filter(params.marginal(LEADER), leader)
    np.testing.assert_allclose(pred.state_probs, probs, atol=1e-10)
    expected_mean, expected_cov = brute_force_gmr(params, leader, probs, LEADER, FOLLOWER)
    np.testing.assert_allclose(pred.mean, expected_mean, atol=1e-9)
    np.testing.assert_allclose(pred.covariance, expected_cov, atol=1e-9)


@pytest.mark.parametrize(
    ("kind", "n_states"), [("hmm", 1), ("hmm", 3), ("hmm", 8), ("hsmm", 3), ("hsmm", 8)]
)
def test_streaming_equals_offline(kind, n_states, rng):
    leader_dims, follower_dims = list(range(6)), list(range(6, 12))
    if kind == "hmm":
        params = random_hmm(n_states, 12, rng)
    else:
        params = random_hsmm(n_states, 12, max_duration=12, rng=rng)
    leader = params.means[np.repeat(rng.integers(n_states, size=8), 5)][:, :6]
    leader = leader + 0.5 * rng.normal(size=leader.shape)
    offline = predict_follower(params, leader, leader_dims, follower_dims)
    predictor = StreamingPredictor(params, leader_dims, follower_dims)
    state = predictor.reset()
    assert state.n_steps == 0
    for t, row in enumerate(leader):
        state, mean, cov = predictor.step(state, row)
        np.testing.assert_allclose(mean, offline.mean[t], atol=1e-10, rtol=0)
        np.testing.assert_allclose(cov, offline.covariance[t], atol=1e-10, rtol=0)
        np.testing.assert_allclose(state.state_probs, offline.state_probs[t], atol=1e-10)
    assert state.n_steps == leader.shape[0]


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_streaming_log_likelihood_equals_path_enumeration(kind, rng):
    if kind == "hmm":
        params = random_hmm(3, 5, rng)
    else:
        params = random_hsmm(3, 5, max_duration=2, rng=rng)
    leader = rng.normal(size=(5, 3))
    _, log_lik = brute_force_filter(params.marginal(LEADER), leader)
    predictor = StreamingPredictor(params, LEADER, FOLLOWER)
    state = predictor.reset()
    for t, row in enumerate(leader):
        state, _, _ = predictor.step(state, row)
        np.testing.assert_allclose(state.log_likelihood, log_lik[t], rtol=1e-10)


def test_streaming_state_is_not_shared_between_runs(rng):
    params = random_hmm(3, 5, rng)
    predictor = StreamingPredictor(params, LEADER, FOLLOWER)
    leader = rng.normal(size=(4, 3))
    start = predictor.reset()
    state_a, mean_a, _ = predictor.step(start, leader[0])
    state_b, mean_b, _ = predictor.step(start, leader[0])
    np.testing.assert_array_equal(mean_a, mean_b)
    state_a, _, _ = predictor.step(state_a, leader[1])
    state_b2, mean_b2, _ = predictor.step(state_b, leader[1])
    np.testing.assert_array_equal(state_a.state_probs, state_b2.state_probs)


@pytest.mark.parametrize(
    ("leader_dims", "follower_dims", "match"),
    [
        ([0, 1], [1, 2], "overlap"),
        ([0, 5], [1], "out of range"),
        ([-1], [1], "out of range"),
        ([0, 0], [1], "repeated"),
        ([], [1], "non-empty"),
        ([0.0, 1.0], [2], "integer"),
        ([0], [[1, 2]], "1-D"),
    ],
)
def test_bad_dims_raise(leader_dims, follower_dims, match, rng):
    params = random_hmm(2, 5, rng)
    leader = rng.normal(size=(3, max(len(leader_dims), 1)))
    with pytest.raises(ValueError, match=match):
        predict_follower(params, leader, leader_dims, follower_dims)
    with pytest.raises(ValueError, match=match):
        StreamingPredictor(params, leader_dims, follower_dims)


def test_bad_leader_raises(rng):
    params = random_hmm(2, 5, rng)
    with pytest.raises(ValueError, match="leader has 2 columns; leader_dims has 3"):
        predict_follower(params, rng.normal(size=(4, 2)), LEADER, FOLLOWER)
    with pytest.raises(ValueError, match="2-D"):
        predict_follower(params, rng.normal(size=3), LEADER, FOLLOWER)
    with pytest.raises(ValueError, match="0 rows"):
        predict_follower(params, np.empty((0, 3)), LEADER, FOLLOWER)
    leader = rng.normal(size=(5, 3))
    leader[3, 1] = np.nan
    leader[4, 0] = np.inf
    with pytest.raises(ValueError, match="leader row 3 contains NaN or inf"):
        predict_follower(params, leader, LEADER, FOLLOWER)
    with pytest.raises(TypeError, match="HMMParams or HSMMParams, found dict"):
        predict_follower({"means": params.means}, leader[:3], LEADER, FOLLOWER)
    with pytest.raises(TypeError, match="found tuple"):
        StreamingPredictor((params,), LEADER, FOLLOWER)


def test_bad_streaming_row_raises(rng):
    predictor = StreamingPredictor(random_hmm(2, 5, rng), LEADER, FOLLOWER)
    state = predictor.reset()
    with pytest.raises(ValueError, match=r"shape \(3,\), found \(2,\)"):
        predictor.step(state, np.zeros(2))
    state, _, _ = predictor.step(state, np.zeros(3))
    with pytest.raises(ValueError, match="step 1 contains NaN"):
        predictor.step(state, np.array([0.0, np.nan, 1.0]))


def _two_actor_demos(n_demos: int, n_steps: int, rng: np.random.Generator):
    """Leader: one sinusoid period at a random speed; follower: the leader lagged, scaled."""
    demos = []
    for _ in range(n_demos):
        speed = rng.uniform(0.8, 1.25)
        lag = 0.15
        t = np.linspace(0.0, 1.0, n_steps) * speed
        phase = np.clip(t, 0.0, 1.0)
        pos = np.sin(2 * np.pi * phase)
        vel = np.gradient(pos, t)
        follower = 0.8 * np.sin(2 * np.pi * np.clip(t - lag, 0.0, 1.0))
        obs = np.column_stack([pos, 0.1 * vel, follower])
        demos.append(obs + 0.01 * rng.normal(size=obs.shape))
    return demos


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_fitted_model_predicts_lagged_follower_better_than_mean_trajectory(kind, rng):
    if kind == "hsmm":
        module = pytest.importorskip("hsmm_study.models.hsmm")
        model = module.GaussianHSMM(n_states=6, n_iter=15, max_duration=40, random_state=0)
    else:
        module = pytest.importorskip("hsmm_study.models.hmm")
        model = module.GaussianHMM(n_states=6, n_iter=15, random_state=0)
    train = _two_actor_demos(10, 80, rng)
    test = _two_actor_demos(4, 80, rng)
    model.fit(np.vstack(train), [len(d) for d in train])
    mean_trajectory = np.mean([d[:, 2] for d in train], axis=0)
    model_err, baseline_err = [], []
    for demo in test:
        pred = predict_follower(model.params_, demo[:, :2], [0, 1], [2])
        model_err.append(np.mean((pred.mean[:, 0] - demo[:, 2]) ** 2))
        baseline_err.append(np.mean((mean_trajectory - demo[:, 2]) ** 2))
        assert np.all(np.isfinite(pred.covariance))
    assert np.sqrt(np.mean(model_err)) < 0.5 * np.sqrt(np.mean(baseline_err))


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_leader_far_outside_the_model_stays_finite(kind, rng):
    params = random_hmm(3, 5, rng) if kind == "hmm" else random_hsmm(3, 5, 4, rng)
    leader = rng.normal(size=(6, 3))
    leader[2:4] += 1e3
    offline = predict_follower(params, leader, LEADER, FOLLOWER)
    predictor = StreamingPredictor(params, LEADER, FOLLOWER)
    state = predictor.reset()
    for t, row in enumerate(leader):
        state, mean, cov = predictor.step(state, row)
        assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
        np.testing.assert_allclose(mean, offline.mean[t], rtol=1e-9, atol=1e-9)
    for array in offline:
        assert np.all(np.isfinite(array))
    np.testing.assert_allclose(offline.state_probs.sum(axis=1), 1.0, atol=1e-12)


def test_prediction_is_causal(rng):
    params = random_hsmm(3, 5, 6, rng)
    leader = rng.normal(size=(12, 3))
    full = predict_follower(params, leader, LEADER, FOLLOWER)
    prefix = predict_follower(params, leader[:7], LEADER, FOLLOWER)
    for full_part, prefix_part in zip(full, prefix, strict=True):
        np.testing.assert_allclose(full_part[:7], prefix_part, atol=1e-12)


def test_left_to_right_hsmm_with_impossible_durations_equals_path_enumeration(rng):
    with np.errstate(divide="ignore"):
        duration_logpmf = np.log([[0.0, 0.5, 0.5], [0.0, 0.0, 1.0], [0.3, 0.7, 0.0]])
    base = random_hsmm(3, 5, 3, rng)
    params = HSMMParams(
        initial_probs=[1.0, 0.0, 0.0],
        transition_matrix=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        means=base.means,
        covariances=base.covariances,
        duration_logpmf=duration_logpmf,
    )
    leader = params.means[[0, 0, 1, 1, 1, 2]][:, LEADER] + 0.3 * rng.normal(size=(6, 3))
    pred = predict_follower(params, leader, LEADER, FOLLOWER)
    probs, _ = brute_force_filter(params.marginal(LEADER), leader)
    np.testing.assert_allclose(pred.state_probs, probs, atol=1e-10)
    np.testing.assert_allclose(pred.state_probs[:2], [[1, 0, 0], [1, 0, 0]], atol=1e-12)
    predictor = StreamingPredictor(params, LEADER, FOLLOWER)
    state = predictor.reset()
    for t, row in enumerate(leader):
        state, mean, _ = predictor.step(state, row)
        np.testing.assert_allclose(mean, pred.mean[t], atol=1e-10)
