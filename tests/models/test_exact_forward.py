"""The exact HSMM forward (``_kernels.hsmm_forward_log``): linear cells on a log reference
per state, rebased from the cells' logs where a linear sum would lose mass, and its exp
and log written as plain arithmetic (``_vexp``, ``_vlog``)."""

import numpy as np
import pytest
from numba import njit

from hsmm_study.models import _kernels, exactness
from hsmm_study.models import inference as inf
from tests.models.oracles import hsmm_oracle
from tests.models.test_exact_extremes import CASE_PARAMS, CASES


@njit(cache=True, fastmath=_kernels.REASSOC_FLAGS, error_model="numpy")
def _exp_and_log(x, y):
    # the kernels' flags: reassociation must not cost the range reduction its accuracy
    out = np.empty((2, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i] = _kernels._vexp(x[i])
        out[1, i] = _kernels._vlog(y[i])
    return out


def test_the_arithmetic_exp_and_log_are_within_3_ulp():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-706.9, 709.0, 200_000), rng.uniform(-50.0, 0.0, 100_000),
                        rng.uniform(-1.0, 1.0, 100_000), [0.0, -706.9, 709.0]])
    y = np.concatenate([np.exp(rng.uniform(-700.0, 700.0, 200_000)),
                        rng.uniform(0.5, 2.0, 200_000), [1.0, 2.0, np.finfo(float).tiny]])
    e, lg = _exp_and_log(x, y)
    ulp = np.finfo(float).eps
    assert np.max(np.abs(e - np.exp(x)) / np.exp(x)) <= 3 * ulp
    exact = np.log(y)
    assert np.max(np.abs(lg - exact) / np.maximum(np.abs(exact), 1.0)) <= 3 * ulp
    # below the range: exact zeros and -inf, never NaN
    e, lg = _exp_and_log(np.array([-707.5, -1e4, -np.inf]), np.zeros(3))
    np.testing.assert_array_equal(e, 0.0)
    np.testing.assert_array_equal(lg, -np.inf)


def _exact_forward(params, log_b):
    starts, ends = inf.sequence_bounds(None, log_b.shape[0])
    dc = exactness.duration_constants(params.duration_logpmf)
    return _kernels.hsmm_forward_log(
        log_b, starts, ends, np.array([0]), exactness.read_only(params.initial_probs),
        exactness.read_only(params.transition_matrix), dc.hazard, dc.continuation,
        dc.log_survival, dc.logpmf, dc.lo, dc.hi)


@pytest.mark.parametrize("case", CASE_PARAMS)
def test_the_exact_forward_is_the_oracle_with_few_log_space_steps(case):
    # the cases on which the scaled pass alone loses paths: the likelihood is the oracle's,
    # and the states whose linear sums cannot be trusted (rebased, or their end mass taken
    # in log space) are a small part of the (state, step) pairs
    params, X = CASES[case](np.random.default_rng(0))
    log_b = inf.log_emission(params, X)
    probs, log_c, lsb, ls, le, events = _exact_forward(params, log_b)
    ll = hsmm_oracle(params, log_b, [0], [log_b.shape[0]])[0][0]
    np.testing.assert_allclose(log_c.sum(), ll, rtol=1e-12)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(lsb, log_b - log_c[:, None], rtol=0, atol=1e-12)
    pairs = log_b.size
    assert events[0] + events[1] <= pairs // 2, (events, pairs)


def test_every_path_of_the_exact_forward_runs_on_the_extremes():
    # rebases, end masses in log space and raised references all occur on the cases the
    # exactness tests check (so each of those paths is compared with the oracle there)
    params, X = CASES["unreachable"](np.random.default_rng(0))
    events = _exact_forward(params, inf.log_emission(params, X))[-1]
    assert np.all(events > 0), events


@pytest.mark.slow  # compiles the recursion a second time (about 3 s CPU)
def test_without_rebasing_the_linear_cells_lose_the_likelihood():
    # the premise of the rebase: with no sum too small to trust (the linear cells alone,
    # on a log reference per state) the cells lose the paths that carry the likelihood
    ref = _kernels._hsmm_forward_ref
    high = _kernels._REF_HIGH

    @njit(fastmath=_kernels.REASSOC_FLAGS, error_model="numpy")
    def unrebased(log_b, starts, ends, seqs, pi, A, h, r, log_surv, logpmf, lo, hi):
        return ref(log_b, starts, ends, seqs, pi, A, h, r, log_surv, logpmf, lo, hi, 0.0,
                   high)

    params, X = CASES["apart"](np.random.default_rng(0))
    log_b = inf.log_emission(params, X)
    starts, ends = inf.sequence_bounds(None, log_b.shape[0])
    dc = exactness.duration_constants(params.duration_logpmf)
    args = (log_b, starts, ends, np.array([0]), exactness.read_only(params.initial_probs),
            exactness.read_only(params.transition_matrix), dc.hazard, dc.continuation,
            dc.log_survival, dc.logpmf, dc.lo, dc.hi)
    ll = hsmm_oracle(params, log_b, starts, ends)[0][0]
    with np.errstate(all="ignore"):
        lost = unrebased(*args)[1].sum()
    assert not abs(lost - ll) <= 1e-6 * abs(ll), (lost, ll)
    np.testing.assert_allclose(_kernels.hsmm_forward_log(*args)[1].sum(), ll, rtol=1e-12)
