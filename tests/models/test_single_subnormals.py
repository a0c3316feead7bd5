"""The scaled HSMM forward and backward flush subnormal results to zero
(``_kernels._flush_subnormals``): no subnormal in their outputs, the results the exact
forward gives where they are representable, and the caller's floating-point mode
(MXCSR) as it was."""

import numpy as np
from numba import njit

from hsmm_study.models import _kernels, exactness
from tests.models.helpers import random_hsmm

_TINY = np.finfo(float).tiny


@njit
def _mxcsr():
    """This thread's MXCSR (0 off x86), read by setting and restoring it."""
    old = _kernels._flush_subnormals()
    _kernels._restore_subnormals(old)
    return old


def _case():
    """An HSMM whose third state's emissions are about exp(-720) of the others on every
    other row: its scaled emissions and the masses through it are subnormal."""
    rng = np.random.default_rng(19)
    params = random_hsmm(rng, n_states=3, max_duration=10)
    lengths = np.array([60, 45])
    log_b = rng.normal(size=(lengths.sum(), 3))
    log_b[::2, 2] -= 720.0
    ends = np.cumsum(lengths)
    dc = exactness.duration_constants(params.duration_logpmf)
    pi = exactness.read_only(params.initial_probs)
    A = exactness.read_only(params.transition_matrix)
    return log_b, ends - lengths, ends, pi, A, dc


def _passes(log_b, starts, ends, pi, A, dc):
    fwd = _kernels.hsmm_forward(log_b, starts, ends, pi, A, dc.hazard, dc.continuation,
                                dc.lo, dc.hi)
    bwd = _kernels.hsmm_backward(fwd[2], fwd[3], fwd[4], starts, ends, np.arange(starts.size),
                                 A, np.ascontiguousarray(np.exp(dc.logpmf)),
                                 np.ascontiguousarray(np.exp(dc.log_survival)),
                                 np.ones(starts.size), dc.lo, dc.hi)
    return fwd, bwd


def test_scaled_hsmm_passes_leave_no_subnormal_result():
    fwd, bwd = _passes(*_case())
    scaled_b = fwd[2]
    assert np.any(scaled_b[::2, 2] == 0.0)  # what was subnormal is zero
    for out in (*fwd[:5], *bwd[:5]):
        values = np.abs(np.asarray(out))
        assert not np.any((values > 0.0) & (values < _TINY))


def test_flushed_scaled_forward_matches_the_exact_forward():
    log_b, starts, ends, pi, A, dc = _case()
    fwd, _ = _passes(log_b, starts, ends, pi, A, dc)
    exact = _kernels.hsmm_forward_log(log_b, starts, ends, np.arange(starts.size), pi, A,
                                      dc.hazard, dc.continuation, dc.log_survival, dc.logpmf,
                                      dc.lo, dc.hi)
    np.testing.assert_allclose(fwd[1], exact[1], rtol=1e-12, atol=1e-12)  # log C per step
    np.testing.assert_allclose(fwd[0], exact[0], rtol=0, atol=1e-12)  # filtered probs


def test_the_callers_floating_point_mode_is_restored():
    before = _mxcsr()
    _passes(*_case())
    assert _mxcsr() == before
    # numpy's arithmetic still keeps subnormals after the kernels ran
    assert np.float64(1e-300) * np.float64(1e-15) > 0.0
