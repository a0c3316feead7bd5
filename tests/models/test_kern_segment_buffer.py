"""The HSMM backward's segment products (``_kernels._hsmm_backward``): each segment's
product of scaled emissions is held by its end frame in one buffer that every sequence
reuses, and it is multiplied by the step's emission inside the loop of the segment sum
over the duration support, with the cells below the support and after the sum's last
64-term chunk multiplied in loops of their own. These tests pin what that layout must
keep: a sequence's results do not depend on the longer sequences before it (their
products must not leak past its end), and the cells on both sides of the support count
as the log-space oracle counts them, in the scaled and the log-space backward."""

import numpy as np
import pytest

from hsmm_study.models import _kernels, exactness, inference
from hsmm_study.models.params import HSMMParams
from tests.models.helpers import random_covariances
from tests.models.oracles import hsmm_oracle

K, MAX_DURATION, LO = 3, 80, 3


def _params(rng):
    """K states whose duration support is ``LO … MAX_DURATION`` (no segment shorter than
    ``LO``: the support's first cell is not the first duration)."""
    A = rng.random((K, K)) + 0.1
    np.fill_diagonal(A, 0.0)
    A /= A.sum(axis=1, keepdims=True)
    pmf = rng.dirichlet(np.ones(MAX_DURATION - LO + 1), size=K)
    with np.errstate(divide="ignore"):
        logpmf = np.log(np.hstack([np.zeros((K, LO - 1)), pmf]))
    pi = rng.random(K) + 0.1
    return HSMMParams(pi / pi.sum(), A, rng.normal(size=(K, 2)), random_covariances(rng, K, 2),
                      logpmf)


def _bounds(lengths):
    ends = np.cumsum(lengths)
    return ends - np.asarray(lengths), ends


def test_a_sequence_after_a_longer_one_gets_the_results_it_gets_alone():
    rng = np.random.default_rng(3)
    params = _params(rng)
    lengths = [150, 9, 70, 20]  # each shorter than the support and than the one before
    log_b = rng.normal(scale=1.5, size=(sum(lengths), K))
    together = inference.posteriors(params, log_b, lengths)
    starts, ends = _bounds(lengths)
    dur = np.zeros((K, MAX_DURATION))
    for t0, t1 in zip(starts, ends, strict=True):
        alone = inference.posteriors(params, log_b[t0:t1])
        np.testing.assert_array_equal(together.state_probs[t0:t1], alone.state_probs)
        np.testing.assert_array_equal(together.start_probs[t0:t1], alone.start_probs)
        dur += alone.duration_counts
    np.testing.assert_allclose(together.duration_counts, dur, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("kernel", ["scaled", "log"])
def test_support_edges_count_as_the_oracle_counts_them(kernel):
    """Sequence ends at every distance from the support's start (lengths above
    ``LO + 64``: a sum that ends at a whole 64-term chunk before the cell of the segment
    that reaches the end, whose product the loop after the sum multiplies)."""
    rng = np.random.default_rng(4)
    params = _params(rng)
    lengths = [140, 71, 30]
    log_b = rng.normal(scale=1.0, size=(sum(lengths), K))
    starts, ends = _bounds(lengths)
    ll, gamma, dur, fin, trans = hsmm_oracle(params, log_b, starts, ends)
    dc = exactness.duration_constants(params.duration_logpmf)
    seqs = np.arange(len(lengths))
    pi = exactness.read_only(params.initial_probs)
    A = exactness.read_only(params.transition_matrix)
    if kernel == "scaled":
        fwd = exactness.hsmm_scaled_forward(log_b, starts, ends, pi, A, dc, True)
        assert not fwd.risky.any()  # the scaled backward is what EM would use here
        out = _kernels.hsmm_backward(
            fwd.scaled_b, fwd.start, fwd.end, starts, ends, seqs, A,
            np.ascontiguousarray(np.exp(dc.logpmf)),
            np.ascontiguousarray(np.exp(dc.log_survival)), np.ones(seqs.size), dc.lo, dc.hi)
        log_likelihood = exactness.log_likelihood_per_sequence(fwd.log_c, starts)
    else:
        _, log_c, lsb, ls, le, _ = _kernels.hsmm_forward_log(
            log_b, starts, ends, seqs, pi, A, dc.hazard, dc.continuation, dc.log_survival,
            dc.logpmf, dc.lo, dc.hi)
        with np.errstate(divide="ignore"):
            log_A = np.ascontiguousarray(np.log(A))
        out = _kernels.hsmm_backward_log(lsb, ls, le, starts, ends, seqs, log_A, dc.logpmf,
                                         dc.log_survival, np.zeros(seqs.size), dc.lo, dc.hi)
        out = (out[0], None, out[3], out[4], out[5])
        log_likelihood = exactness.log_likelihood_per_sequence(log_c, starts)
    np.testing.assert_allclose(log_likelihood, ll, rtol=1e-12)
    np.testing.assert_allclose(out[0], gamma, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out[2], dur, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out[3], fin, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out[4], trans, rtol=1e-9, atol=1e-12)
    assert dur[:, : LO - 1].max() == 0.0 and out[2][:, : LO - 1].max() == 0.0
