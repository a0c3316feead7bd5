"""Exact inference at the extremes, against the log-space numpy oracle (T in the hundreds,
too long to enumerate): emissions about 1e-300 apart per frame, a state that is
unreachable for a long stretch while the data sit at its mean, and durations in the
hundreds of frames. The scaled pass alone loses paths on each of them (a test checks
that), so these results come from the certificates and the log-space fallback; they must
match the oracle to 1e-9 (log-likelihoods to 1e-12 relative)."""

import functools

import numpy as np
import pytest

from hsmm_study.models import exactness
from hsmm_study.models import inference as inf
from hsmm_study.models.durations import gaussian_logpmf
from hsmm_study.models.params import HSMMParams
from tests.models.oracles import hsmm_oracle


def _apart(rng):
    """Three states in a cycle whose means are 37.2 sd apart (log-densities about 692
    nats, i.e. 1e-300, apart per frame); the data jump between the means."""
    A = np.roll(np.eye(3), 1, axis=1)
    means = np.array([[0.0], [37.2], [74.4]])
    params = HSMMParams(np.full(3, 1 / 3), A, means, np.ones((3, 1, 1)),
                        gaussian_logpmf([8.0, 12.0, 6.0], [2.0, 3.0, 1.5], 30))
    states = np.repeat(rng.integers(3, size=15), rng.integers(3, 16, size=15))[:150]
    X = means[states] + 0.3 * rng.normal(size=(states.size, 1))
    return params, X


def _unreachable(rng):
    """State 1 (37.2 sd from the data) can only be entered at the first frame, and the
    data sit at state 0's mean for 100 frames, then at state 1's for 100: state 1's
    only segment falls about 69000 nats behind in 100 frames, then it is the only good path
    (state 0 must end near frame 100 and hand over to state 2, far from everything)."""
    A = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    means = np.array([[0.0], [37.2], [100.0]])
    params = HSMMParams(np.array([0.5, 0.5, 0.0]), A, means, np.ones((3, 1, 1)),
                        gaussian_logpmf([100.0, 200.0, 100.0], [2.0, 5.0, 10.0], 220))
    X = np.full((200, 1), 37.2) + 0.3 * rng.normal(size=(200, 1))
    X[:100] = 0.3 * rng.normal(size=(100, 1))
    return params, X


def _long_durations(rng):
    """Two states 37.2 sd apart with durations of about 300 and 120 frames (max_duration
    400): the data sit at state 0's mean for 100 frames, then at state 1's for 350, so
    every good path needs a long segment that the scaled pass has long given up."""
    A = np.array([[0.0, 1.0], [1.0, 0.0]])
    means = np.array([[0.0], [37.2]])
    params = HSMMParams(np.array([0.5, 0.5]), A, means, np.ones((2, 1, 1)),
                        gaussian_logpmf([300.0, 120.0], [5.0, 10.0], 400))
    X = np.full((450, 1), 37.2) + 0.3 * rng.normal(size=(450, 1))
    X[:100] = 0.3 * rng.normal(size=(100, 1))
    return params, X


CASES = {"apart": _apart, "unreachable": _unreachable, "long_durations": _long_durations}
#: The long-duration case's oracle costs seconds: in the full suite only (the fast set stays
#: under 60 s CPU in a fresh clone, issue 19).
CASE_PARAMS = [pytest.param(name, marks=pytest.mark.slow) if name == "long_durations" else name
               for name in sorted(CASES)]


@functools.cache
def _case(case: str, censor: bool):
    """The case's params, log-emissions and oracle (computed once: the tests below share it)."""
    params, X = CASES[case](np.random.default_rng(0))
    log_b = inf.log_emission(params, X)
    starts, ends = inf.sequence_bounds(None, log_b.shape[0])
    return params, log_b, hsmm_oracle(params, log_b, starts, ends, censor)


@pytest.mark.parametrize("censor", [True, False])
@pytest.mark.parametrize("case", CASE_PARAMS)
def test_extremes_match_the_log_space_oracle(case, censor):
    params, log_b, (ll, gamma, dur, fin, trans) = _case(case, censor)
    assert np.all(np.isfinite(ll))
    np.testing.assert_allclose(inf.score(params, log_b, censor_final_segment=censor), ll[0],
                               rtol=1e-12)
    fwd = inf.forward(params, log_b, censor_final_segment=censor)
    np.testing.assert_allclose(fwd.log_likelihood, ll, rtol=1e-12)
    post = inf.posteriors(params, log_b, censor_final_segment=censor)
    np.testing.assert_allclose(post.log_likelihood, ll, rtol=1e-12)
    np.testing.assert_allclose(post.state_probs, gamma, rtol=0, atol=1e-9)
    np.testing.assert_allclose(post.duration_counts, dur, rtol=0, atol=1e-9)
    np.testing.assert_allclose(post.censored_counts, fin, rtol=0, atol=1e-9)
    np.testing.assert_allclose(post.transition_counts, trans, rtol=0, atol=1e-9)
    if censor:  # the filter: every prefix likelihood, and the online steps
        filt = inf.filter_states(params, log_b)
        t = log_b.shape[0] // 3
        prefix = hsmm_oracle(params, log_b[: t + 1], [0], [t + 1])[0][0]
        np.testing.assert_allclose(filt.log_likelihood[t], prefix, rtol=1e-12)
        np.testing.assert_allclose(filt.log_likelihood[-1], ll[0], rtol=1e-12)  # the whole
        state = inf.filter_init(params)
        for row in log_b:
            state, probs, _ = inf.filter_step(params, state, row)
        np.testing.assert_allclose(probs, filt.state_probs[-1], rtol=0, atol=1e-9)
        np.testing.assert_allclose(state.log_likelihood, filt.log_likelihood[-1], rtol=1e-12)


@pytest.mark.parametrize("case", CASE_PARAMS)
def test_the_extremes_defeat_the_scaled_pass_alone(case):
    # the premise: the scaled forward alone is not exact on these cases (its
    # log-likelihood is below the oracle's), so the test above checks the exact paths
    params, log_b, oracle = _case(case, True)
    starts, ends = inf.sequence_bounds(None, log_b.shape[0])
    fwd = exactness.hsmm_scaled_forward(log_b, starts, ends, params.initial_probs,
                                        np.ascontiguousarray(params.transition_matrix),
                                        exactness.duration_constants(params.duration_logpmf),
                                        True)
    ll = oracle[0][0]
    assert fwd.risky[0]
    assert not fwd.log_c.sum() >= ll - 1e-6, (fwd.log_c.sum(), ll)
