"""An upper-bound pass that stops a sequence leaves that sequence's later rows zero in
every output (``_kernels._hsmm_forward`` / ``_hmm_forward``), the scaled emissions
included, although the forwards take the emissions' exponentials for every row ahead of
the recursion."""

import numpy as np

from hsmm_study.models import _kernels, exactness
from tests.models.helpers import random_hmm, random_hsmm


def _case(rng, n_states):
    lengths = np.array([40, 25])
    log_b = rng.normal(scale=2.0, size=(lengths.sum(), n_states))
    ends = np.cumsum(lengths)
    return log_b, ends - lengths, ends


def _assert_stopped(outputs, starts, ends, rows):
    """Rows after each sequence's first ``rows`` are zero in every (T, K) output."""
    for out in outputs:
        for t0, t1 in zip(starts, ends, strict=True):
            assert np.any(out[t0 : t0 + rows] != 0.0)
            np.testing.assert_array_equal(out[t0 + rows : t1], 0.0)


def test_a_stopped_hsmm_upper_pass_leaves_its_later_rows_zero():
    rng = np.random.default_rng(5)
    params = random_hsmm(rng, n_states=3, max_duration=12)
    log_b, starts, ends = _case(rng, 3)
    dc = exactness.duration_constants(params.duration_logpmf)
    pi = exactness.read_only(params.initial_probs)
    A = exactness.read_only(params.transition_matrix)
    low = _kernels.hsmm_forward(log_b, starts, ends, pi, A, dc.hazard, dc.continuation,
                                dc.lo, dc.hi)
    # tol < 0: no row can pass the check, so each sequence stops after its first chunk
    up = _kernels.hsmm_forward_up(log_b, starts, ends, np.arange(2), pi, A, *dc.upper_pair,
                                  dc.lo, dc.hi, low[1], -1.0)
    assert np.all(np.isinf(up[-1]))
    probs, _, scaled_b, start, end, _ = up
    _assert_stopped((probs, scaled_b, start, end), starts, ends, _kernels._CHECK_ROWS)


def test_a_stopped_hmm_upper_pass_leaves_its_later_rows_zero():
    rng = np.random.default_rng(6)
    params = random_hmm(rng, n_states=3)
    log_b, starts, ends = _case(rng, 3)
    pi = exactness.read_only(params.initial_probs)
    A = exactness.read_only(params.transition_matrix)
    low = _kernels.hmm_forward(log_b, starts, ends, pi, A)
    up = _kernels.hmm_forward_up(log_b, starts, ends, np.arange(2), pi, A, low[1], -1.0)
    assert np.all(np.isinf(up[-1]))
    alpha, _, scaled_b, _ = up
    _assert_stopped((alpha, scaled_b), starts, ends, _kernels._CHECK_ROWS)
