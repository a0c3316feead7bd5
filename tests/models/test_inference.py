"""Inference oracles: brute-force enumeration, references, filter, HMM/HSMM/GMM equalities."""


import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM as HmmlearnHMM
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import logsumexp

from hsmm_study.models import inference as inf
from hsmm_study.models.params import HMMParams, HSMMParams
from tests.models import oracles
from tests.models.enumeration import best_path, enumerate_hmm, enumerate_hsmm, runs_of
from tests.models.helpers import left_to_right_hsmm, random_hmm, random_hsmm


def brute_force_hmm(params, log_b):
    """Enumeration of every state path: log-likelihood, posteriors, best path."""
    ll, gamma, _, _, _, _, scores = enumerate_hmm(params, log_b)
    return ll, gamma, best_path(scores)


def brute_force_hsmm(params, log_b, censor_final_segment=True):
    """Every segmentation; the final segment weighs S(d) (censored) or p(d): log-likelihood,
    posteriors, non-final and final duration counts, best path."""
    ll, gamma, _, dur, cens, _, scores = enumerate_hsmm(params, log_b, censor_final_segment)
    return ll, gamma, dur, cens, best_path(scores)


@pytest.mark.parametrize("T", [1, 2, 4, 6])
@pytest.mark.parametrize("seed", [0, 1])
def test_hmm_matches_brute_force(T, seed):
    rng = np.random.default_rng(seed)
    params = random_hmm(rng, n_states=3)
    log_b = inf.log_emission(params, rng.normal(size=(T, 2)))
    ll, gamma, best = brute_force_hmm(params, log_b)
    post = inf.posteriors(params, log_b)
    np.testing.assert_allclose(post.log_likelihood[0], ll, rtol=1e-12)
    np.testing.assert_allclose(post.state_probs, gamma, atol=1e-12)
    np.testing.assert_allclose(inf.score(params, log_b), ll, rtol=1e-12)
    vit = inf.viterbi(params, log_b)
    np.testing.assert_array_equal(vit.states, best)
    beta = inf.backward(params, log_b)
    np.testing.assert_allclose(inf.forward(params, log_b).state_probs * beta, gamma, atol=1e-12)
    np.testing.assert_allclose(beta[-1], 1.0)


@pytest.mark.parametrize("T", [1, 3, 5, 6])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hsmm_matches_brute_force(T, seed):
    rng = np.random.default_rng(seed)
    params = random_hsmm(rng, n_states=3, max_duration=4)
    log_b = inf.log_emission(params, rng.normal(size=(T, 2)))
    ll, gamma, dur, cens, best = brute_force_hsmm(params, log_b)
    post = inf.posteriors(params, log_b)
    np.testing.assert_allclose(post.log_likelihood[0], ll, rtol=1e-12)
    np.testing.assert_allclose(post.state_probs, gamma, atol=1e-12)
    np.testing.assert_allclose(post.duration_counts, dur, atol=1e-12)
    np.testing.assert_allclose(post.censored_counts, cens, atol=1e-12)
    np.testing.assert_allclose(post.start_probs.sum(), dur.sum() + cens.sum(), rtol=1e-12)
    # the segment-start message at t=0 weighted by the initial probs is the whole likelihood
    np.testing.assert_allclose((params.initial_probs * inf.backward(params, log_b)[0]).sum(),
                               1.0, rtol=1e-12)
    np.testing.assert_array_equal(inf.viterbi(params, log_b).states, best)


def test_hsmm_multiple_sequences_never_cross_boundaries():
    rng = np.random.default_rng(3)
    params = random_hsmm(rng, n_states=2, max_duration=5)
    X = rng.normal(size=(9, 2))
    log_b = inf.log_emission(params, X)
    post = inf.posteriors(params, log_b, lengths=[4, 5])
    for t0, t1, i in ((0, 4, 0), (4, 9, 1)):
        ll, gamma, dur, cens, _ = brute_force_hsmm(params, log_b[t0:t1])
        np.testing.assert_allclose(post.log_likelihood[i], ll, rtol=1e-12)
        np.testing.assert_allclose(post.state_probs[t0:t1], gamma, atol=1e-12)
    np.testing.assert_allclose(post.transition_counts.sum(),
                               post.start_probs.sum() - 2.0, rtol=1e-10)


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_compiled_kernels_match_numpy_reference(kind):
    rng = np.random.default_rng(7)
    if kind == "hmm":
        params = random_hmm(rng, n_states=4, n_dims=3)
    else:
        params = random_hsmm(rng, n_states=4, n_dims=3, max_duration=7)
    lengths = np.array([15, 1, 22, 9])
    log_b = inf.log_emission(params, 2.0 * rng.normal(size=(lengths.sum(), 3)))
    starts, ends = inf.sequence_bounds(lengths, lengths.sum())
    post = inf.posteriors(params, log_b, lengths)
    if kind == "hmm":
        ll, gamma, trans = oracles.hmm_oracle(params, log_b, starts, ends)
    else:
        ll, gamma, dur, cens, trans = oracles.hsmm_oracle(params, log_b, starts, ends)
        np.testing.assert_allclose(post.duration_counts, dur, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(post.censored_counts, cens, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(post.log_likelihood, ll, rtol=1e-11)
    np.testing.assert_allclose(post.state_probs, gamma, atol=1e-10)
    np.testing.assert_allclose(post.transition_counts, trans, rtol=1e-9, atol=1e-12)


def test_hsmm_with_geometric_durations_equals_hmm():
    rng = np.random.default_rng(11)
    hmm = random_hmm(rng, n_states=3)
    stay = np.array([0.6, 0.8, 0.7])
    A = hmm.transition_matrix.copy()
    np.fill_diagonal(A, 0.0)
    A /= A.sum(axis=1, keepdims=True)
    hmm_A = stay[:, None] * np.eye(3) + (1 - stay)[:, None] * A
    hmm = HMMParams(hmm.initial_probs, hmm_A, hmm.means, hmm.covariances)
    max_duration = 400
    d = np.arange(1, max_duration + 1)
    logpmf = np.log(1 - stay)[:, None] + (d - 1)[None, :] * np.log(stay)[:, None]
    logpmf -= logsumexp(logpmf, axis=1, keepdims=True)
    hsmm = HSMMParams(hmm.initial_probs, A, hmm.means, hmm.covariances, logpmf)
    log_b = inf.log_emission(hmm, rng.normal(size=(60, 2)))
    p_hmm, p_hsmm = inf.posteriors(hmm, log_b, [25, 35]), inf.posteriors(hsmm, log_b, [25, 35])
    np.testing.assert_allclose(p_hsmm.log_likelihood, p_hmm.log_likelihood, rtol=1e-10)
    np.testing.assert_allclose(p_hsmm.state_probs, p_hmm.state_probs, atol=1e-9)
    np.testing.assert_allclose(inf.filter_states(hsmm, log_b).state_probs,
                               inf.filter_states(hmm, log_b).state_probs, atol=1e-9)


def test_uniform_transitions_give_gmm_responsibilities():
    rng = np.random.default_rng(5)
    base = random_hmm(rng, n_states=4, n_dims=3)
    weights = base.initial_probs
    params = HMMParams(weights, np.tile(weights, (4, 1)), base.means, base.covariances)
    log_b = inf.log_emission(params, rng.normal(size=(30, 3)))
    joint = log_b + np.log(weights)
    resp = np.exp(joint - logsumexp(joint, axis=1, keepdims=True))
    post = inf.posteriors(params, log_b)
    np.testing.assert_allclose(post.state_probs, resp, atol=1e-12)
    np.testing.assert_allclose(post.log_likelihood[0], logsumexp(joint, axis=1).sum(), rtol=1e-12)


def test_hmm_log_likelihood_equals_hmmlearn():
    rng = np.random.default_rng(2)
    params = random_hmm(rng, n_states=4, n_dims=3)
    X = rng.normal(size=(80, 3))
    lengths = [30, 50]
    ref = HmmlearnHMM(n_components=4, covariance_type="full", init_params="", params="")
    ref.startprob_ = params.initial_probs
    ref.transmat_ = params.transition_matrix
    ref.means_ = params.means
    ref.covars_ = params.covariances
    ours = inf.score(params, inf.log_emission(params, X), lengths)
    np.testing.assert_allclose(ours, ref.score(X, lengths), rtol=1e-8)
    np.testing.assert_allclose(inf.posteriors(params, inf.log_emission(params, X), lengths)
                               .state_probs, ref.predict_proba(X, lengths), atol=1e-8)


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_filter_step_loop_equals_filter_states(kind):
    rng = np.random.default_rng(9)
    params = random_hmm(rng, 4, 2) if kind == "hmm" else random_hsmm(rng, 4, 2, max_duration=9)
    log_b = inf.log_emission(params, rng.normal(size=(50, 2)))
    batch = inf.filter_states(params, log_b)
    state = inf.filter_init(params)
    probs, logliks = [], []
    for row in log_b:
        state, p, increment = inf.filter_step(params, state, row)
        probs.append(p)
        logliks.append(state.log_likelihood)
    np.testing.assert_allclose(np.array(probs), batch.state_probs, atol=1e-10)
    np.testing.assert_allclose(np.array(logliks), batch.log_likelihood, atol=1e-10, rtol=0)
    np.testing.assert_allclose(batch.log_likelihood[-1], inf.score(params, log_b), rtol=1e-12)
    # the unchecked step (StreamingPredictor's) is the same step, bit for bit
    state = unchecked = inf.filter_init(params)
    for row in log_b:
        state, p, inc = inf.filter_step(params, state, row)
        unchecked, q, inc_q = inf.filter_step(params, unchecked, row, check=False)
        assert np.array_equal(p, q) and inc == inc_q
        assert np.array_equal(state.log_probs, unchecked.log_probs)


def test_filter_is_finite_for_an_observation_far_outside_the_data():
    params = left_to_right_hsmm()
    X = inf.sample(params, 40, random_state=0).X
    X[20] = 1e4
    log_b = inf.log_emission(params, X)
    res = inf.filter_states(params, log_b)
    assert np.all(np.isfinite(res.state_probs)) and np.all(np.isfinite(res.log_likelihood))
    # mass below ~1e-300 may be dropped by the scaled emissions' exp clip
    np.testing.assert_allclose(res.state_probs.sum(axis=1), 1.0, atol=1e-6)
    post = inf.posteriors(params, log_b)
    assert np.all(np.isfinite(post.state_probs))
    state = inf.filter_init(params)
    for row in log_b:
        state, p, _ = inf.filter_step(params, state, row)
        assert np.all(np.isfinite(p))
    np.testing.assert_allclose(state.log_likelihood, res.log_likelihood[-1], rtol=1e-10)


def test_sampling_reproducible_and_respects_structure():
    params = left_to_right_hsmm()
    a = inf.sample(params, 200, random_state=4)
    b = inf.sample(params, 200, random_state=4)
    np.testing.assert_array_equal(a.X, b.X)
    runs = runs_of(a.states)
    assert all(d <= params.max_duration for _, d in runs)
    assert all((k2 - k1) % 3 == 1 for (k1, _), (k2, _) in zip(runs, runs[1:], strict=False))
    hmm = random_hmm(np.random.default_rng(0))
    s = inf.sample(hmm, 5000, random_state=1)
    counts = np.zeros((3, 3))
    np.add.at(counts, (s.states[:-1], s.states[1:]), 1)
    np.testing.assert_allclose(counts / counts.sum(1, keepdims=True), hmm.transition_matrix,
                               atol=0.05)


def test_inference_validation_errors():
    params = random_hmm(np.random.default_rng(0))
    log_b = np.zeros((5, 3))
    with pytest.raises(ValueError, match="sum to 4"):
        inf.posteriors(params, log_b, lengths=[2, 2])
    with pytest.raises(ValueError, match=r"shape \(T, 3\)"):
        inf.forward(params, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="NaN"):
        inf.viterbi(params, np.full((5, 3), np.nan))
    impossible = np.zeros((5, 3))
    impossible[2] = -np.inf
    with pytest.raises(ValueError, match="row 2 is -inf for every state"):
        inf.backward(params, impossible)
    with pytest.raises(ValueError, match="positive"):
        inf.score(params, log_b, lengths=[5, 0])
    with pytest.raises(ValueError, match="1-d integer array"):
        inf.score(params, log_b, lengths=[2.5, 2.5])
    with pytest.raises(ValueError, match="1-d integer array"):
        inf.score(params, log_b, lengths=[])
    with pytest.raises(TypeError, match="HMMParams"):
        inf.filter_init("model")
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        inf.filter_step(params, inf.filter_init(params), np.zeros(2))
    with pytest.raises(ValueError, match="n_steps"):
        inf.sample(params, 0)
    with pytest.raises(ValueError, match=r"shape \(T, 2\)"):
        inf.log_emission(params, np.zeros((4, 3)))


def _log_density_cases(rng):
    """``(X, params, chol)`` of four random HMMs and data far from them."""
    from hsmm_study.models.gaussian import cholesky

    for n_steps, n_states, n_dims in ((40, 4, 5), (1, 3, 6), (7, 1, 1), (300, 8, 12)):
        params = random_hmm(rng, n_states=n_states, n_dims=n_dims)
        X = 3.0 * rng.normal(size=(n_steps, n_dims))
        yield X, params, cholesky(params.covariances)


def test_compiled_log_density_matches_gaussian_module():
    from hsmm_study.models import _kernels
    from hsmm_study.models.gaussian import log_density

    for X, params, chol in _log_density_cases(np.random.default_rng(6)):
        np.testing.assert_allclose(_kernels.gaussian_log_density(X, params.means, chol),
                                   log_density(X, params.means, params.covariances),
                                   rtol=1e-12, atol=1e-10)


@pytest.mark.slow  # compiles a second signature of the kernel (0.3-0.5 s CPU); the package
# passes contiguous rows (EM's X, the streaming predictor's leader row)
def test_compiled_log_density_of_a_non_contiguous_view():
    from hsmm_study.models import _kernels
    from hsmm_study.models.gaussian import log_density

    rng = np.random.default_rng(6)
    for X, params, chol in _log_density_cases(rng):
        # a non-contiguous view (as a leader slice of the joint observation) gives the same
        wide = np.hstack([X, rng.normal(size=(X.shape[0], 2))])[:, :X.shape[1]]
        np.testing.assert_allclose(_kernels.gaussian_log_density(wide, params.means, chol),
                                   log_density(X, params.means, params.covariances),
                                   rtol=1e-12, atol=1e-10)


def test_segments_of_a_viterbi_path():
    states = np.array([0, 0, 1, 1, 1, 2, 2, 0, 1])
    seg = inf.segments(states, lengths=[5, 4])
    np.testing.assert_array_equal(seg, [[0, 0, 0, 2], [0, 1, 2, 3], [1, 2, 0, 2],
                                        [1, 0, 2, 1], [1, 1, 3, 1]])
    with pytest.raises(ValueError, match="1-d"):
        inf.segments(states[None])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_states=st.integers(1, 4),
       max_duration=st.integers(1, 6), lengths=st.lists(st.integers(1, 12), min_size=1,
                                                         max_size=3))
def test_hsmm_kernels_match_reference_on_random_models(seed, n_states, max_duration, lengths):
    rng = np.random.default_rng(seed)
    params = random_hsmm(rng, n_states=n_states, max_duration=max_duration)
    log_b = inf.log_emission(params, 1.5 * rng.normal(size=(sum(lengths), 2)))
    starts, ends = inf.sequence_bounds(lengths, sum(lengths))
    for censor in (True, False):
        ll, gamma, dur, cens, trans = oracles.hsmm_oracle(params, log_b, starts, ends,
                                                                censor_final_segment=censor)
        post = inf.posteriors(params, log_b, lengths, censor_final_segment=censor)
        np.testing.assert_allclose(post.log_likelihood, ll, rtol=1e-10)
        if not np.all(np.isfinite(ll)):
            continue  # no segment can end at a sequence's last frame (complete variant)
        np.testing.assert_allclose(post.state_probs, gamma, atol=1e-9)
        np.testing.assert_allclose(post.duration_counts + post.censored_counts, dur + cens,
                                   atol=1e-9)
    filt = inf.filter_states(params, log_b[: lengths[0]])
    state = inf.filter_init(params)
    for row in log_b[: lengths[0]]:
        state, probs, _ = inf.filter_step(params, state, row)
    np.testing.assert_allclose(probs, filt.state_probs[-1], atol=1e-10)


@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_underflow_fallback_when_the_closest_state_is_unreachable(kind):
    # the first frame sits near state 2, but only state 0 can start: exp(log_b - max)
    # underflows for every reachable state and the log-space normaliser takes over
    hsmm = left_to_right_hsmm()
    params = hsmm if kind == "hsmm" else HMMParams(
        hsmm.initial_probs, 0.9 * np.eye(3) + 0.1 * hsmm.transition_matrix,
        hsmm.means, hsmm.covariances)
    X = inf.sample(params, 12, random_state=3).X
    X[0] = 100.0 * hsmm.means[2]
    log_b = inf.log_emission(params, X)
    assert log_b[0, 2] - log_b[0, 0] > 1000
    starts, ends = inf.sequence_bounds(None, 12)
    ref = (oracles.hsmm_oracle if kind == "hsmm" else oracles.hmm_oracle)(
        params, log_b, starts, ends)
    post = inf.posteriors(params, log_b)
    np.testing.assert_allclose(post.log_likelihood, ref[0], rtol=1e-12)
    np.testing.assert_allclose(post.state_probs, ref[1], atol=1e-10)
    filt = inf.filter_states(params, log_b)
    np.testing.assert_allclose(filt.state_probs[0], [1.0, 0.0, 0.0], atol=1e-12)
    state = inf.filter_init(params)
    state, probs, increment = inf.filter_step(params, state, log_b[0])
    np.testing.assert_allclose(increment, log_b[0, 0], rtol=1e-12)


def test_duration_constants_are_computed_once_per_params_object():
    # score() and the filters reuse one model's hazards (and, once computed, their logs
    # and the upper-bound pair) instead of recomputing them per call
    from hsmm_study.models import exactness
    from tests.models.helpers import left_to_right_hsmm

    params = left_to_right_hsmm()
    dc = exactness.params_duration_constants(params)
    assert exactness.params_duration_constants(params) is dc
    other = params.marginal([0])  # another params object: its own constants
    assert exactness.params_duration_constants(other) is not dc
    fresh = exactness.duration_constants(params.duration_logpmf)
    for name in ("hazard", "continuation", "lo", "hi", "log_hazard", "log_continuation"):
        np.testing.assert_array_equal(getattr(dc, name), getattr(fresh, name))
    state = inf.filter_init(params)
    assert state.log_hazard is dc.log_hazard
