"""Exact inference for sequences a model fits badly: path-enumeration oracles.

Every check compares against the enumeration of all state paths (every segmentation for
an HSMM), in log space, for models whose competing paths are hundreds of nats apart (far
apart means, tiny variances, peaked duration pmfs whose linear values underflow, zero
entries, an unreachable state). The scaled kernels alone lose such paths (the first two
cases are the measured failures of the scaled-only version); the results here must be
exact to 1e-9: log-likelihoods, state posteriors, segment starts, duration and
transition counts, the offline and online filters and Viterbi.
"""

import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from hsmm_study.models import exactness
from hsmm_study.models import inference as inf
from hsmm_study.models.params import HMMParams, HSMMParams
from tests.models.enumeration import enumerate_hmm, enumerate_hsmm

ATOL = 1e-9


def check_against_enumeration(params, log_b, lengths, censor_final_segment=True):
    """Every inference output of ``params`` on ``log_b`` (sequences ``lengths``) against
    enumeration, to ``ATOL`` (log-likelihoods, which are hundreds of nats here, also)."""
    hsmm = isinstance(params, HSMMParams)
    kwargs = {"censor_final_segment": censor_final_segment} if hsmm else {}
    post = inf.posteriors(params, log_b, lengths, **kwargs)
    fwd = inf.forward(params, log_b, lengths, **kwargs)
    bounds = np.cumsum([0, *lengths])
    K = params.n_states
    totals = np.zeros((2, K, params.max_duration if hsmm else 1))
    trans_total, initial_total = np.zeros((K, K)), np.zeros(K)
    for i, (t0, t1) in enumerate(itertools.pairwise(bounds)):
        seg = log_b[t0:t1]
        ref = (enumerate_hsmm(params, seg, censor_final_segment) if hsmm
               else enumerate_hmm(params, seg))
        ll, gamma, seg_starts, dur, fin, trans, path_scores = ref
        if not np.isfinite(ll):
            assert post.log_likelihood[i] == -np.inf and fwd.log_likelihood[i] == -np.inf
            continue
        np.testing.assert_allclose(post.log_likelihood[i], ll, rtol=0, atol=ATOL)
        np.testing.assert_allclose(fwd.log_likelihood[i], ll, rtol=0, atol=ATOL)
        np.testing.assert_allclose(post.state_probs[t0:t1], gamma, rtol=0, atol=ATOL)
        np.testing.assert_allclose(post.state_probs[t0:t1].sum(axis=1), 1.0, atol=ATOL)
        trans_total += trans
        initial_total += gamma[0]
        if hsmm:
            np.testing.assert_allclose(post.start_probs[t0:t1], seg_starts, rtol=0, atol=ATOL)
            totals += np.stack([dur, fin])
        # Viterbi: the best score, reached by the path it returns (ties allowed)
        vit = inf.viterbi(params, seg, **kwargs)
        best = max(path_scores.values())
        np.testing.assert_allclose(vit.log_prob[0], best, rtol=0, atol=ATOL)
        np.testing.assert_allclose(path_scores[tuple(int(k) for k in vit.states)], best,
                                   rtol=0, atol=ATOL)
        # the filter at every t is the censored enumeration of the prefix up to t
        filt = inf.filter_states(params, seg)
        state = inf.filter_init(params)
        for t in range(seg.shape[0]):
            if t == seg.shape[0] - 1 and (censor_final_segment or not hsmm):
                prefix = ref  # the censored enumeration of the whole sequence, done above
            else:
                prefix = (enumerate_hsmm(params, seg[: t + 1]) if hsmm
                          else enumerate_hmm(params, seg[: t + 1]))
            state, probs, _ = inf.filter_step(params, state, seg[t])
            np.testing.assert_allclose(filt.log_likelihood[t], prefix[0], rtol=0, atol=ATOL)
            np.testing.assert_allclose(filt.state_probs[t], prefix[1][-1], rtol=0, atol=ATOL)
            np.testing.assert_allclose(state.log_likelihood, prefix[0], rtol=0, atol=ATOL)
            np.testing.assert_allclose(probs, prefix[1][-1], rtol=0, atol=ATOL)
    if hsmm:
        np.testing.assert_allclose(post.duration_counts, totals[0], rtol=0, atol=ATOL)
        np.testing.assert_allclose(post.censored_counts, totals[1], rtol=0, atol=ATOL)
    np.testing.assert_allclose(post.transition_counts, trans_total, rtol=0, atol=ATOL)
    np.testing.assert_allclose(post.initial_counts, initial_total, rtol=0, atol=ATOL)
    for name in ("state_probs", "transition_counts", "initial_counts"):
        assert np.all(np.isfinite(getattr(post, name))), name
    if hsmm:
        assert np.all(np.isfinite(post.start_probs))
    return post


def _alternating_hsmm():
    return HSMMParams(np.array([1.0, 0.0]), np.array([[0.0, 1.0], [1.0, 0.0]]),
                      np.array([[0.0], [40.0]]), np.ones((2, 1, 1)),
                      np.log(np.full((2, 5), 0.2)))


@pytest.mark.parametrize("censor, exact", [(True, -809.8772369099), (False, -810.7935276418)])
def test_alternating_far_apart_states(censor, exact):
    # the scaled-only kernels gave -810.7935 (censored) and -812.1798 (complete)
    params = _alternating_hsmm()
    log_b = inf.log_emission(params, np.zeros((8, 1)))
    np.testing.assert_allclose(inf.score(params, log_b, censor_final_segment=censor), exact,
                               rtol=0, atol=1e-9)
    check_against_enumeration(params, log_b, [8], censor_final_segment=censor)


def _peaked_gaussian_hsmm(max_duration=120):
    d = np.arange(1, max_duration + 1)
    logits = -0.5 * (d - 50.0) ** 2  # mean 50, sd 1, not truncated: exp underflows
    logpmf = np.tile(logits - logsumexp(logits), (2, 1))
    return HSMMParams(np.array([0.5, 0.5]), np.array([[0.0, 1.0], [1.0, 0.0]]),
                      np.zeros((2, 1)), np.ones((2, 1, 1)), logpmf)


def test_peaked_durations_complete_final_segment():
    params = _peaked_gaussian_hsmm()
    log_b = inf.log_emission(params, np.zeros((11, 1)))
    # the scaled-only kernels gave -inf here (the pmf at 11 is exp(-760))
    np.testing.assert_allclose(inf.score(params, log_b, censor_final_segment=False),
                               -771.5272624038, rtol=0, atol=1e-9)
    check_against_enumeration(params, log_b, [11], censor_final_segment=False)
    # 12 frames: the score was right, but every posterior row was 0 and start_probs NaN
    log_b = inf.log_emission(params, np.zeros((12, 1)))
    post = inf.posteriors(params, log_b, censor_final_segment=False)
    np.testing.assert_allclose(post.state_probs.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(post.start_probs[0], [0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(post.censored_counts[:, 11], [0.5, 0.5], atol=1e-12)
    assert np.all(np.isfinite(post.start_probs))


def _far_model(rng, kind, n_states, max_duration, spacing, unreachable):
    """Far-apart means (``spacing`` standard deviations), tiny or unit variances, peaked
    and partly zero duration pmfs, optionally a state nothing can reach."""
    K = n_states
    means = spacing * rng.permutation(K)[:, None].astype(float)  # equally spaced: ties
    var = rng.choice([1.0, 1e-2])
    covs = np.tile(var * np.eye(1), (K, 1, 1))
    pi = rng.dirichlet(np.ones(K))
    A = rng.dirichlet(np.ones(K), size=K)
    if kind == "hmm":  # no state keeps itself for long
        A[np.arange(K), np.arange(K)] *= 1e-3
        A /= A.sum(axis=1, keepdims=True)
    if kind == "hsmm":
        if K > 1:
            np.fill_diagonal(A, 0.0)
            A /= A.sum(axis=1, keepdims=True)
        d = np.arange(1, max_duration + 1)
        centre = rng.integers(1, max_duration + 1, size=K)
        width = rng.choice([0.2, 0.5, 2.0], size=K)
        logpmf = -0.5 * ((d[None, :] - centre[:, None]) / width[:, None]) ** 2
        zero = rng.random((K, max_duration)) < 0.2
        zero[np.arange(K), centre - 1] = False
        logpmf[zero] = -np.inf
        logpmf -= logsumexp(logpmf, axis=1, keepdims=True)
    if unreachable and K > 2:
        pi[-1] = 0.0
        A[:, -1] = 0.0
        A[-1] = np.eye(K)[0] if kind == "hsmm" else A[-1]
        pi /= pi.sum()
        A /= A.sum(axis=1, keepdims=True)
    if kind == "hsmm":
        return HSMMParams(pi, A, means, covs, logpmf)
    return HMMParams(pi, A, means, covs)


def _forced_model(rng, kind, n_states, max_duration, spacing):
    """Sparse transitions (one or two successors per state), one starting state, short
    duration supports and the data at the starting state's mean: the dominant paths must
    end their segment and pass through states ``spacing`` standard deviations away,
    which the paths that left earlier already paid for (the structure of the first case)."""
    K = n_states
    means = spacing * np.arange(K)[:, None].astype(float)
    covs = np.tile(np.eye(1), (K, 1, 1))
    pi = np.eye(K)[0]
    A = np.zeros((K, K))
    for k in range(K):
        succ = [j for j in range(K) if j != k or kind == "hmm"]
        chosen = rng.choice(succ, size=min(len(succ), int(rng.integers(1, 3))), replace=False)
        A[k, chosen] = rng.dirichlet(np.ones(chosen.size))
    if kind == "hmm":
        return HMMParams(pi, A, means, covs)
    logpmf = rng.normal(scale=rng.choice([0.0, 1.0, 300.0]), size=(K, max_duration))
    logpmf[rng.random((K, max_duration)) < 0.3] = -np.inf
    logpmf[:, 0] = np.where(np.isfinite(logpmf).any(axis=1), logpmf[:, 0], 0.0)
    logpmf -= logsumexp(logpmf, axis=1, keepdims=True)
    return HSMMParams(pi, A, means, covs, logpmf)


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("kind", ["hmm", "hsmm"])
def test_generated_far_apart_models_match_enumeration(kind, seed):
    rng = np.random.default_rng(1000 + seed)
    K = int(rng.integers(2, 4))
    max_duration = int(rng.integers(2, 5))
    spacing = float(rng.choice([40.0, 60.0]))
    if seed % 2:
        params = _far_model(rng, kind, K, max_duration, spacing, unreachable=seed % 3 == 0)
    else:
        params = _forced_model(rng, kind, K, max_duration, spacing)
    top = 9 if K == 2 else 6
    lengths = [int(x) for x in rng.integers(max(2, top - 3), top, size=rng.integers(1, 3))]
    # each sequence follows a path of the model, except at one or two frames that sit at
    # another state's mean: there the prefix favours that state by hundreds of nats, while
    # the structure makes its continuations worse still, so the path the data came from
    # wins in the end although the filter found it hundreds of nats behind
    X = []
    for i, n in enumerate(lengths):
        states = inf.sample(params, n, random_state=seed * 7 + i).states
        x = params.means[states] + rng.choice([0.0, 0.5]) * rng.normal(size=(n, 1))
        jumps = rng.choice(n, size=min(n, int(rng.integers(1, 3))), replace=False)
        x[jumps] = params.means[rng.integers(K, size=jumps.size)]
        X.append(x)
    X = np.vstack(X)
    log_b = inf.log_emission(params, X)
    for censor in ((True, False) if kind == "hsmm" else (True,)):
        check_against_enumeration(params, log_b, lengths, censor_final_segment=censor)


def _cycle_hsmm(rng):
    """The first case generalised: states in a cycle (or two successors), one starting
    state, short and partly zero duration supports, the data at the first state's mean
    and the others 40-60 standard deviations away (so paths tie exactly)."""
    K, D = int(rng.integers(2, 4)), int(rng.integers(2, 6))
    A = np.roll(np.eye(K), 1, axis=1)
    if K == 3 and rng.random() < 0.5:
        A = 0.5 * (A + np.roll(np.eye(K), 2, axis=1))
    logpmf = rng.normal(scale=rng.choice([0.0, 1.0]), size=(K, D))
    logpmf[rng.random((K, D)) < 0.25] = -np.inf
    logpmf[:, 0] = np.where(np.isfinite(logpmf).any(axis=1), logpmf[:, 0], 0.0)
    logpmf -= logsumexp(logpmf, axis=1, keepdims=True)
    spacing = rng.choice([40.0, 60.0])
    means = np.concatenate([[0.0], spacing * (1 + rng.permutation(K - 1))])[:, None]
    params = HSMMParams(np.eye(K)[0], A, means, np.ones((K, 1, 1)), logpmf)
    top = 9 if K == 2 else 7
    lengths = [int(n) for n in rng.integers(D + 1, top, size=int(rng.integers(1, 3)))]
    return params, np.zeros((sum(lengths), 1)), lengths


def _reveal_hmm(rng):
    """An HMM whose filter is misled: the data sit at state 0 until a last frame at state
    2, which only state 1 leads to; the path through state 1 is 800+ nats behind until
    that frame, then ties with the best one."""
    s = rng.choice([40.0, 60.0])
    means = np.array([[0.0], [s], [2 * s]])
    A = np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    A[0, :2] = rng.dirichlet(np.ones(2))
    pi = np.zeros(3)
    pi[:2] = rng.dirichlet(np.ones(2))
    params = HMMParams(pi, A, means, np.ones((3, 1, 1)))
    lengths = [int(n) for n in rng.integers(3, 7, size=int(rng.integers(1, 3)))]
    X = np.vstack([np.r_[np.zeros(n - 1), 2 * s][:, None] for n in lengths])
    return params, X, lengths


FAMILIES = {"cycle_hsmm": _cycle_hsmm, "reveal_hmm": _reveal_hmm}


@pytest.mark.parametrize("seed", range(16))
@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_structured_far_apart_families_match_enumeration(family, seed):
    params, X, lengths = FAMILIES[family](np.random.default_rng(seed))
    log_b = inf.log_emission(params, X)
    for censor in ((True, False) if isinstance(params, HSMMParams) else (True,)):
        check_against_enumeration(params, log_b, lengths, censor_final_segment=censor)


@pytest.mark.slow
def test_the_families_defeat_the_scaled_pass_alone(monkeypatch):
    # the oracles above can fail: without the log-space pass (a bound that accepts
    # every scaled result) a good part of these cases is wrong
    monkeypatch.setattr(exactness, "EXACT_RTOL", 1e300)
    failures = 0
    for family in FAMILIES.values():
        for seed in range(16):
            params, X, lengths = family(np.random.default_rng(seed))
            log_b = inf.log_emission(params, X)
            try:
                for censor in ((True, False) if isinstance(params, HSMMParams) else (True,)):
                    check_against_enumeration(params, log_b, lengths, censor)
            except AssertionError:
                failures += 1
    assert failures >= 8
    params = _alternating_hsmm()
    log_b = inf.log_emission(params, np.zeros((8, 1)))
    assert abs(inf.score(params, log_b) - -809.8772369099) > 0.5


def test_well_fitted_sequences_stay_on_the_scaled_path():
    # the bound does not send ordinary sequences to log space (that is the speed)
    from tests.models.helpers import left_to_right_hsmm

    params = left_to_right_hsmm()
    X = inf.sample(params, 120, random_state=0).X
    log_b = inf.log_emission(params, X)
    fwd = exactness.hsmm_forward(log_b, *inf.sequence_bounds(None, 120), params.initial_probs,
                                 np.ascontiguousarray(params.transition_matrix),
                                 exactness.duration_constants(params.duration_logpmf), True)
    assert not fwd.risky.any()


def test_long_sequences_are_certified_by_the_backward_pass(monkeypatch):
    # 3000 ambiguous frames: the forward bound (G ~ 1100 nats) does not certify the
    # scaled pass, its backward messages do, so no log-space pass runs; the result equals
    # the log-space one
    from hsmm_study.models import _kernels
    from tests.models.helpers import left_to_right_hsmm

    params = left_to_right_hsmm()
    X = inf.sample(params, 3000, random_state=1).X
    X += np.random.default_rng(0).normal(size=X.shape)
    log_b = inf.log_emission(params, X)
    fwd = exactness.hsmm_scaled_forward(log_b, *inf.sequence_bounds(None, 3000),
                                        params.initial_probs,
                                        np.ascontiguousarray(params.transition_matrix),
                                        exactness.duration_constants(params.duration_logpmf),
                                        True)
    assert fwd.risky.all() and 660 < fwd.gap[0] < 1300  # the two limits: 665 and 1358

    def refuse(*args):
        raise AssertionError("the log-space backward ran")

    monkeypatch.setattr(_kernels, "hsmm_backward_log", refuse)
    post = inf.posteriors(params, log_b)
    monkeypatch.undo()
    monkeypatch.setattr(exactness, "_SECOND_ORDER_LIMIT", -np.inf)  # now it must run
    forced = inf.posteriors(params, log_b)
    np.testing.assert_allclose(post.log_likelihood, forced.log_likelihood, rtol=1e-12)
    np.testing.assert_allclose(post.state_probs, forced.state_probs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(post.duration_counts, forced.duration_counts, rtol=0,
                               atol=1e-8)


def test_backward_messages_are_exact_or_infinite():
    params = _alternating_hsmm()
    log_b = inf.log_emission(params, np.zeros((8, 1)))
    beta = inf.backward(params, log_b)
    assert not np.any(np.isnan(beta))
    np.testing.assert_allclose((params.initial_probs * beta[0]).sum(), 1.0, rtol=1e-12)


@pytest.mark.parametrize("censor", [True, False])
def test_truncated_duration_support_is_skipped_exactly(censor):
    # supports [lo_k, hi_k] inside 1 … max_duration (zero below lo, above hi, and a hole):
    # the kernels loop over the support only; padding the pmf with more zero durations
    # changes nothing, and both agree with the log-space reference
    from hsmm_study.models.durations import duration_support, gaussian_logpmf, truncate_negligible
    from tests.models import oracles
    from tests.models.helpers import random_covariances

    rng = np.random.default_rng(5)
    logpmf = truncate_negligible(gaussian_logpmf([6.0, 13.0, 5.0], [0.6, 0.9, 0.4], 20))
    logpmf[1, 10] = -np.inf  # a hole inside the support
    logpmf -= logsumexp(logpmf, axis=1, keepdims=True)
    lo, hi = duration_support(logpmf)
    assert np.all(lo > 1) and np.all(hi < 20)
    A = np.array([[0.0, 0.7, 0.3], [0.5, 0.0, 0.5], [0.9, 0.1, 0.0]])
    means = 3.0 * rng.normal(size=(3, 2))
    covs = random_covariances(rng, 3, 2)
    params = HSMMParams(np.array([0.6, 0.4, 0.0]), A, means, covs, logpmf)
    padded = HSMMParams(params.initial_probs, A, means, covs,
                        np.hstack([logpmf, np.full((3, 25), -np.inf)]))
    lengths = np.array([40, 23, 31])
    X = inf.sample(params, int(lengths.sum()), random_state=2).X
    log_b = inf.log_emission(params, X)
    starts, ends = inf.sequence_bounds(lengths, int(lengths.sum()))
    ll, gamma, dur, fin, trans = oracles.hsmm_oracle(params, log_b, starts, ends,
                                                           censor_final_segment=censor)
    for model in (params, padded):
        post = inf.posteriors(model, log_b, lengths, censor_final_segment=censor)
        np.testing.assert_allclose(post.log_likelihood, ll, rtol=1e-12)
        np.testing.assert_allclose(post.state_probs, gamma, rtol=0, atol=1e-10)
        np.testing.assert_allclose(post.duration_counts[:, :20], dur, rtol=0, atol=1e-10)
        np.testing.assert_allclose(post.censored_counts[:, :20], fin, rtol=0, atol=1e-10)
        np.testing.assert_allclose(post.transition_counts, trans, rtol=0, atol=1e-10)
        assert np.all(post.duration_counts[:, 20:] == 0)
        filt = inf.filter_states(model, log_b[:40])
        state = inf.filter_init(model)
        for row in log_b[:40]:
            state, probs, _ = inf.filter_step(model, state, row)
        np.testing.assert_allclose(probs, filt.state_probs[-1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(state.log_likelihood, filt.log_likelihood[-1], rtol=1e-13)
    np.testing.assert_array_equal(inf.viterbi(padded, log_b, lengths, censor).states,
                                  inf.viterbi(params, log_b, lengths, censor).states)


def test_forward_only_calls_are_certified_by_the_upper_pass(monkeypatch):
    # the 3000 ambiguous frames above: the forward bound does not certify score(), the
    # upper-bound pass does (nothing that matters underflows), so no log-space forward
    # runs, and the score equals the log-space one
    from hsmm_study.models import _kernels
    from tests.models.helpers import left_to_right_hsmm

    params = left_to_right_hsmm()
    X = inf.sample(params, 3000, random_state=1).X
    X += np.random.default_rng(0).normal(size=X.shape)
    log_b = inf.log_emission(params, X)
    forced = inf.forward(params, log_b)  # the log-space forward runs here
    assert exactness.needs_log_space(*_scaled_gap(params, log_b), 0.0, 1).all()

    def refuse(*args):
        raise AssertionError("the log-space forward ran")

    monkeypatch.setattr(_kernels, "hsmm_forward_log", refuse)
    fwd = inf.forward(params, log_b)
    np.testing.assert_allclose(fwd.log_likelihood, forced.log_likelihood, rtol=1e-12)
    np.testing.assert_allclose(fwd.state_probs, forced.state_probs, rtol=0, atol=1e-9)


def _scaled_gap(params, log_b):
    starts, ends = inf.sequence_bounds(None, log_b.shape[0])
    fwd = exactness.hsmm_scaled_forward(log_b, starts, ends, params.initial_probs,
                                        np.ascontiguousarray(params.transition_matrix),
                                        exactness.duration_constants(params.duration_logpmf),
                                        True)
    return fwd.gap, starts, ends


def _scaled_and_upper(params, log_b, starts, ends, tols):
    """The scaled forward's outputs and the upper-bound pass's for each early-stop ``tol``."""
    from hsmm_study.models import _kernels

    seqs = np.arange(starts.size)
    pi, A = params.initial_probs, np.ascontiguousarray(params.transition_matrix)
    if isinstance(params, HSMMParams):
        dc = exactness.duration_constants(params.duration_logpmf)
        low = _kernels.hsmm_forward(log_b, starts, ends, pi, A, dc.hazard, dc.continuation,
                                    dc.lo, dc.hi)
        return low, [_kernels.hsmm_forward_up(log_b, starts, ends, seqs, pi, A,
                                              *dc.upper_pair, dc.lo, dc.hi, low[1], tol)
                     for tol in tols]
    low = _kernels.hmm_forward(log_b, starts, ends, pi, A)
    return low, [_kernels.hmm_forward_up(log_b, starts, ends, seqs, pi, A, low[1], tol)
                 for tol in tols]


@pytest.mark.parametrize("seed", range(16))
@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_upper_and_scaled_passes_bracket_the_exact_likelihood(family, seed):
    # the certificate's premise: the scaled pass bounds every prefix likelihood from
    # below, the upper-bound pass from above, on the cases where the scaled pass loses
    # hundreds of nats
    params, X, lengths = FAMILIES[family](np.random.default_rng(seed))
    log_b = inf.log_emission(params, X)
    starts, ends = inf.sequence_bounds(lengths, log_b.shape[0])
    low, (up,) = _scaled_and_upper(params, log_b, starts, ends, (np.inf,))
    for t0, t1 in zip(starts, ends, strict=True):
        for t in range(t0, t1):
            exact = (enumerate_hsmm(params, log_b[t0:t + 1]) if isinstance(params, HSMMParams)
                     else enumerate_hmm(params, log_b[t0:t + 1]))[0]
            lower = low[1][t0:t + 1].sum()
            with np.errstate(divide="ignore"):
                upper = up[1][t0:t + 1].sum() + np.log(up[0][t].sum())
            assert lower <= exact + 1e-9 and exact <= upper + 1e-9, (t, lower, exact, upper)


def test_the_upper_pass_stops_early_with_the_same_decisions():
    # the upper-bound pass stops a sequence at its first row that exceeds the scaled
    # pass's prefix likelihood by more than 2 EXACT_RTOL; certification (which asks for
    # EXACT_RTOL at every row of the full pass) decides the same, and a stopped sequence
    # keeps zero rows after its stop
    from tests.models.test_exact_extremes import CASES

    problems = [FAMILIES[name](np.random.default_rng(seed)) for seed in range(16)
                for name in ("cycle_hsmm", "reveal_hmm")]
    problems += [(*CASES[name](np.random.default_rng(0)), None) for name in sorted(CASES)]
    for seed in range(4):  # the HMM's reveal at frame 5 of 60, then its last state
        params = FAMILIES["reveal_hmm"](np.random.default_rng(seed))[0]
        problems.append((params, np.r_[np.zeros(5), np.full(55, params.means[2, 0])][:, None],
                         [60]))
    stopped = {HSMMParams: 0, HMMParams: 0}
    for params, X, lengths in problems:
        log_b = inf.log_emission(params, X)
        starts, ends = inf.sequence_bounds(lengths, log_b.shape[0])
        seqs = np.arange(starts.size)
        scaled, (full, early) = _scaled_and_upper(params, log_b, starts, ends,
                                                  (np.inf, exactness.EXACT_RTOL))
        low = scaled[1]
        np.testing.assert_array_equal(exactness.upper_certifies(low, early, starts, ends, seqs),
                                      exactness.upper_certifies(low, full, starts, ends, seqs))
        for s in np.flatnonzero(early[-1] == np.inf):
            t0, t1 = starts[s], ends[s]
            cut = np.flatnonzero((early[1][t0:t1] == 0.0) & (full[1][t0:t1] != 0.0))
            if cut.size:  # stopped before its end: nothing computed after the stop
                stopped[type(params)] += 1
                assert np.all(early[0][t0 + cut[0]:t1] == 0.0)
                assert np.all(early[1][t0 + cut[0]:t1] == 0.0)
    assert stopped[HSMMParams] >= 3 and stopped[HMMParams] >= 1, stopped
