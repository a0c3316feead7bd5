"""Compiled (numba) time recursions for the HMM and the explicit-duration HSMM.

All kernels take the concatenated log-emissions (T, K) and the sequence bounds
``starts``/``ends``. Each recursion is written once: the rows of one sequence
(:func:`_hmm_rows`, :func:`_hsmm_rows`; the online filter step is one such row) as
``inline="always"`` functions that take their arithmetic as arguments, the HMM and HSMM
forward and backward over the sequences (:func:`_hmm_forward`, :func:`_hsmm_forward`,
:func:`_hmm_backward`, :func:`_hsmm_backward`) as plain functions that read it from the
global ``ar``, a module of the arithmetic's functions (``_SCALED``, ``_UPPER``, ``_LOG``).
:func:`_specialised` compiles such a function's code with each arithmetic bound to ``ar``
as a ``cache=True`` kernel of its own (numba would copy an inlined body into a wrapper,
which costs more); what a log-space pass does after the recursion is part of its
arithmetic (``forward_out``, ``backward_out``):

- scaled (``hmm_forward``, ``hsmm_backward``, ...): probabilities with per-step normaliser
  ``log C_t = log sum_k pred_t(k) b_t(k)``; ``scaled_b[t, k] = exp(log_b[t, k] - log C_t)``
  is shared by the forward and backward passes. Fast; the HSMM kernels let LLVM
  vectorise the (state, duration) reductions (``REASSOC_FLAGS``; the inlined arithmetic takes
  the flags of the kernel it is compiled in).
- upper bound (``*_forward_up``): the scaled arithmetic with every product of nonzero
  factors that underflows raised to the smallest normal double, so that its results bound
  the exact ones from above (``exactness.upper_certifies`` compares them with the scaled
  pass's, which bound them from below).
- log space (``*_log``): the logs of the same quantities, products as sums and sums as
  log-sum-exp, with the same normalisation, so their outputs are the same quantities in
  log form. Exact for any sequence, 4-22x slower (K=8, T=250:
  ``benchmarks/bench_kernels.py``); the log-sum-exp skips terms more than 50 below its
  largest (``_EXP_ZERO``: negligible within its rounding). The HSMM forward is the
  exception: ``hsmm_forward_log`` is its own recursion (:func:`_hsmm_forward_ref`), the
  scaled arithmetic on a log reference per state, rebased from the cells' logs where a
  linear sum could lose mass, with an exp and a log written as arithmetic that LLVM
  vectorises (:func:`_vexp`, :func:`_vlog`); 1.4-1.8x the scaled forward's time, its
  outputs the log-space ones to rounding.

An arithmetic is a handful of small functions: ``mul`` (product), ``lin`` (a value as a
linear count), ``dot`` (sum of products over a range), ``vecmat`` (row vector times
matrix), ``ahead`` and ``emit`` (a forward's emission exponentials, taken for all rows
ahead of the recursion, and one step's normalisation), ``mass_hazard`` (an HSMM state's
predicted and ending mass), ``segments`` (an HSMM state's segment products advanced one
step, its backward message and duration counts),
``count`` (a linear count from two factors), ``backward_row`` (an HMM backward message
and its transition counts), plus its zero and one. ``inference`` runs the scaled kernels and
recomputes in log space every sequence for which it cannot prove that underflow is
negligible (``exactness``). Duration loops run over each state's support
``lo[k] … hi[k]``. Rows passed per step come from :func:`_borrowed` arrays (no
reference counting). The pure-numpy oracles they are tested against are in
``tests/models/oracles.py``.

Everything stays in this one file: numba's disk cache of a kernel is invalidated by a
change of the kernel's own file only, so an inlined function elsewhere could leave a stale
compiled kernel behind.
"""

from types import FunctionType, ModuleType

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_MAX_EXP = 700.0
_FAST_MIN = 1e-250
_TINY = np.finfo(np.float64).tiny  # the smallest normal double
#: log-sum-exp skips the terms more than this below its largest (each below 2e-22 of the
#: sum: up to 10^4 of them move it by less than 2e-18 relative, within its rounding)
_EXP_ZERO = -50.0
#: fastmath flags of the kernels whose reductions numba should vectorise (reassociation; no
#: inf/NaN flags), also used by em._moment_sums; those kernels also take
#: ``error_model="numpy"`` (hsmm_forward_log's ``_vlog`` needs it to vectorise): one set of
#: flags, so that numba compiles the functions they call once for all of them
REASSOC_FLAGS = {"nsz", "arcp", "contract", "reassoc"}


@intrinsic
def _borrowed(typingctx, arr):
    """``arr`` without its reference count: the same data, shape and strides, no meminfo.
    Passing it (or a row of it) to a function costs no atomic reference-count updates
    (numba's run once per call and argument otherwise, and were a fifth to a quarter of the
    scaled HSMM forward's time where it passed rows per step). Valid only while ``arr``
    lives: never return or store it."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, value=args[0])
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    return arr(arr), codegen


# -- allocation (np.zeros and np.full compile four functions each per fastmath flags) -----


@njit
def _full(n, m, value):
    """``_full(n, m, value)`` (float64) as a loop: one small function per kernel flags
    instead of numba's ``np.zeros``/``np.full`` (about 0.1 s of compilation each)."""
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            out[i, j] = value
    return out


@njit
def _full1(n, value):
    """``np.full(n, value)`` (float64) as a loop (:func:`_full`)."""
    out = np.empty(n)
    for i in range(n):
        out[i] = value
    return out


# -- the scaled arithmetic (inlined: it takes the flags of the wrapper it is compiled in) ---


@njit(inline="always")
def _mul(a, b):
    return a * b


@njit(inline="always")
def _lin(x):
    return x


@njit(inline="always")
def _dot(x, y, first, stop):
    acc = 0.0
    for d in range(first, stop):
        acc += x[d] * y[d]
    return acc


@njit(inline="always")
def _vecmat_by(mul, X, i, M, out):
    """``out[k] = sum_j mul(X[i, j], M[j, k])``, skipping the zero entries of ``X[i]``."""
    n = out.shape[0]
    for k in range(n):
        out[k] = 0.0
    for j in range(X.shape[1]):
        a = X[i, j]
        if a != 0.0:
            for k in range(n):
                out[k] += mul(a, M[j, k])


@njit(inline="always")
def _vecmat(X, i, M, out):
    _vecmat_by(_mul, X, i, M, out)


@njit(inline="always")
def _mass_hazard_by(mul, q_k, hazard_k, lo_k, hi_k):
    """``(sum_d q_k[d], sum_d mul(q_k[d], hazard_k[d]))`` over ``d < hi_k`` (the hazard is
    0 below ``lo_k``), in one pass."""
    mass = 0.0
    hm = 0.0
    for d in range(hi_k):
        v = q_k[d]
        mass += v
        hm += mul(v, hazard_k[d])
    return mass, hm


@njit(inline="always")
def _mass_hazard(q_k, hazard_k, lo_k, hi_k):
    return _mass_hazard_by(_mul, q_k, hazard_k, lo_k, hi_k)


@njit(inline="always")
def _segments(q, q_sup, b, pmf_sup, bend_sup, dur_sup, st, first, n_prod, last, has_fin,
              final, scale, terms):
    """Multiply the segment products ``q[d]`` (``d < n_prod``; a new segment's ``q[0]``
    holds 1) by this step's emission ``b``; return ``(sum_d q[d] pmf[d] bend[d] + fin,
    fin)`` over the support ``first <= d < stop`` (``q_sup``, ``pmf_sup``, ``bend_sup``,
    ``dur_sup``: those cells of ``q`` and of the rows of ``pmf``, ``bend`` and ``dur``),
    adding ``st * q[d] pmf[d] bend[d]`` to ``dur[d]``, with ``fin = q[last] final scale``
    (the final segment) if ``has_fin``, else 0. The product and the sum share one loop
    (LLVM vectorises it); the cells of the sum beyond ``n_prod`` run past the sequence's
    end, where ``q`` and ``bend`` are zero, and the loop keeps its bounds (its vectorised
    sums round as they did); ``terms``, the log arithmetic's scratch, is unused."""
    stop = first + q_sup.shape[0]
    for d in range(min(first, n_prod)):
        q[d] *= b
    acc = 0.0
    for d in range(stop - first):
        p = q_sup[d] * b
        q_sup[d] = p
        v = p * pmf_sup[d] * bend_sup[d]
        acc += v
        dur_sup[d] += st * v
    for d in range(max(stop, first), n_prod):
        q[d] *= b
    fin = 0.0
    if has_fin:
        fin = q[last] * final * scale
    return acc + fin, fin


@njit(inline="always")
def _count(a, b):
    return a * b


@njit(cache=True, fastmath=False)
def _normaliser_log(pred_mass, log_b_row):
    m = -np.inf
    n = pred_mass.shape[0]
    for k in range(n):
        if pred_mass[k] > 0.0:
            v = np.log(pred_mass[k]) + log_b_row[k]
            if v > m:
                m = v
    if m == -np.inf:
        return m
    s = 0.0
    for k in range(n):
        if pred_mass[k] > 0.0:
            s += np.exp(np.log(pred_mass[k]) + log_b_row[k] - m)
    return m + np.log(s)


@njit(inline="always")
def _row_exps(log_b_row, out_row):
    """Write ``exp(log_b - max log_b)`` into ``out_row``; return the maximum."""
    n = log_b_row.shape[0]
    m = log_b_row[0]
    for k in range(1, n):
        if log_b_row[k] > m:
            m = log_b_row[k]
    for k in range(n):
        out_row[k] = np.exp(log_b_row[k] - m)
    return m


@njit(cache=True, fastmath=False)
def _exps_ahead(log_b, starts, ends, seqs, out, row_max):
    """:func:`_row_exps` of every row of the sequences ``seqs``, into ``out`` and
    ``row_max``: the exponentials of a forward's emission steps, which do not depend on the
    recursion, taken ahead of it in one loop (strict, as :func:`_normalise` is)."""
    for si in range(seqs.shape[0]):
        for t in range(starts[seqs[si]], ends[seqs[si]]):
            row_max[t] = _row_exps(log_b[t], out[t])


@njit(cache=True, fastmath=False)
def _normalise(pred_mass, log_b_row, out_row, m):
    """The emission step after :func:`_row_exps` (``out_row`` holds ``exp(log_b - m)``,
    ``m = max log_b``): write ``exp(log_b - log C)`` into ``out_row``; return ``log C`` and
    ``m``.

    An entry whose ``exp(log_b - max)`` would underflow is computed as
    ``exp(log_b - log C)`` directly, so a scaled emission is never lost while it is
    representable (it matters when ``C`` is far below the largest emission). Not inlined,
    and strict in every wrapper: ``fastmath=False`` is explicit because numba otherwise
    compiles a callee with the flags of its first caller (the fast HSMM wrappers' or the
    strict HMM ones'), so that results depended on which kernel a process compiled first."""
    n = pred_mass.shape[0]
    c = 0.0
    for k in range(n):
        c += pred_mass[k] * out_row[k]
    if c > _FAST_MIN:
        log_c = m + np.log(c)
        inv = 1.0 / c
        for k in range(n):
            if log_b_row[k] - m > -_MAX_EXP:
                out_row[k] *= inv
            else:
                out_row[k] = np.exp(log_b_row[k] - log_c)
        return log_c, m
    log_c = _normaliser_log(pred_mass, log_b_row)
    for k in range(n):
        e = log_b_row[k] - log_c
        if e > _MAX_EXP:
            e = _MAX_EXP  # only when log C is far below a state's emission: flagged inexact
        out_row[k] = np.exp(e)
    return log_c, m


# -- the upper-bound arithmetic: the scaled one, with underflow raised to _TINY ----------


@njit(inline="always")
def _mul_up(a, b):
    """``a * b``, or ``_TINY`` where the product of two nonzero factors falls below it: an
    upper bound of the exact product of two upper bounds (exact zeros stay zero, NaN
    stays NaN). Without branches (the factors are never negative), so that the loops
    vectorise."""
    v = a * b
    lift = _TINY if (a > 0.0) & (b > 0.0) else 0.0
    return lift if v < lift else v


@njit(inline="always")
def _vecmat_up(X, i, M, out):
    _vecmat_by(_mul_up, X, i, M, out)


@njit(inline="always")
def _mass_hazard_up(q_k, hazard_k, lo_k, hi_k):
    return _mass_hazard_by(_mul_up, q_k, hazard_k, lo_k, hi_k)


@njit(inline="always")
def _raise_up(log_b_row, out_row, lc, m):
    """Every scaled emission of a possible state raised to at least ``_TINY``; the
    returned maximum is ``inf`` (the pass proves nothing) where the emission step had to
    clip an emission."""
    for k in range(out_row.shape[0]):
        if log_b_row[k] > -np.inf:
            if log_b_row[k] - lc > _MAX_EXP:
                m = np.inf
            if out_row[k] < _TINY:
                out_row[k] = _TINY
    return lc, m


@njit(inline="always")
def _normalise_up(pred_mass, log_b_row, out_row, m):
    """:func:`_normalise` in the upper-bound arithmetic (:func:`_raise_up`)."""
    lc, m = _normalise(pred_mass, log_b_row, out_row, m)
    return _raise_up(log_b_row, out_row, lc, m)


# -- the log-space arithmetic ---------------------------------------------------------


@njit(inline="always")
def _log_mul(a, b):
    return a + b


@njit(inline="always")
def _exp(x):
    return np.exp(x)


@njit(inline="always")
def _lse_row(values, offset, first, stop):
    """``log sum_{d in [first, stop)} exp(values[d] + offset[d])`` (the log ``dot``)."""
    m = -np.inf
    for d in range(first, stop):
        v = values[d] + offset[d]
        if v > m:
            m = v
    if m == -np.inf:
        return m
    acc = 0.0
    for d in range(first, stop):
        x = values[d] + offset[d] - m
        if x > _EXP_ZERO:  # a negligible term: skipped, not exponentiated
            acc += np.exp(x)
    return m + np.log(acc)


@njit(inline="always")
def _lse_plain(values, first, stop):
    """``log sum_{d in [first, stop)} exp(values[d])``."""
    m = -np.inf
    for d in range(first, stop):
        if values[d] > m:
            m = values[d]
    if m == -np.inf:
        return m
    acc = 0.0
    for d in range(first, stop):
        x = values[d] - m
        if x > _EXP_ZERO:
            acc += np.exp(x)
    return m + np.log(acc)


@njit(inline="always")
def _log_vecmat(X, i, M, out):
    """``out[k] = log sum_j exp(X[i, j] + M[j, k])``."""
    for k in range(out.shape[0]):
        out[k] = _lse_row(X[i], M[:, k], 0, X.shape[1])


@njit(inline="always")
def _log_emit(log_pred, log_b_row, out_row):
    """``log C = log sum_k exp(log_pred + log_b)``; writes ``log_b - log C`` (or -inf when
    no state can emit the row) into ``out_row``; returns ``(log C, log C)`` (the scaled
    pass's underflow bound has no use here)."""
    K = log_pred.shape[0]
    lc = _lse_row(log_pred, log_b_row, 0, K)
    for k in range(K):
        out_row[k] = log_b_row[k] - lc if lc > -np.inf else -np.inf
    return lc, lc


@njit(inline="always")
def _no_exps_ahead(log_b, starts, ends, seqs, out, row_max):
    """The log arithmetic's :func:`_exps_ahead`: nothing (its emission step takes no
    exponentials)."""


@njit(inline="always")
def _log_emit_row(log_pred, log_b_row, out_row, m):
    """:func:`_log_emit` as the forward rows call it (``m``, the linear arithmetics' row
    maximum of :func:`_exps_ahead`, is unused)."""
    return _log_emit(log_pred, log_b_row, out_row)


@njit(inline="always")
def _log_mass_hazard(lq_k, log_h_k, lo_k, hi_k):
    return _lse_plain(lq_k, 0, hi_k), _lse_row(lq_k, log_h_k, lo_k - 1, hi_k)


@njit(inline="always")
def _log_segments(lq, lq_sup, lb, lpmf_sup, lbend_sup, dur_sup, st, first, n_prod, last,
                  has_fin, final, scale, terms):
    """:func:`_segments` in log space: ``lq[d] += lb`` (``d < n_prod``), then ``(log(sum_d
    exp(lq[d] + lpmf[d] + lbend[d]) + exp(fin)), fin)`` over ``first <= d < min(stop,
    last)`` (``lbend`` is -inf from ``last`` on), adding ``exp(st + lq[d] + lpmf[d] +
    lbend[d])`` to ``dur[d]``; ``terms`` is scratch (at least ``stop - first + 1``)."""
    for d in range(n_prod):
        lq[d] += lb
    fin = -np.inf
    if has_fin:
        fin = lq[last] + final + scale
    n = max(min(first + lq_sup.shape[0], last) - first, 0)
    for d in range(n):
        terms[d] = lq_sup[d] + lpmf_sup[d] + lbend_sup[d]
    terms[n] = fin
    if st > -np.inf:
        for d in range(n):
            dur_sup[d] += np.exp(st + terms[d])
    return _lse_plain(terms, 0, n + 1), fin


@njit(inline="always")
def _log_count(a, b):
    return np.exp(a + b) if a > -np.inf and b > -np.inf else 0.0


# -- exp and log as plain arithmetic (vectorisable: numba calls libm per element) ------


@intrinsic
def _as_float(typingctx, bits):
    """The double whose bits are the int64 ``bits``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@intrinsic
def _as_int(typingctx, x):
    """The bits of the double ``x`` as an int64."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


_INV_LN2 = 1.4426950408889634
_LN2 = 0.6931471805599453
_LN2_HI = 0.6931471803691238  # ln 2 to 32 bits: its product with an exponent is exact
_LN2_LO = 1.9082149292705877e-10  # ln 2 - _LN2_HI
#: :func:`_vexp` is 0 below this (its results there would be below 4.3 smallest normals)
_VEXP_MIN = -707.0


# _vexp and _vlog are not numba-inlined (``inline="always"``): their call sites in
# hsmm_forward_log cost a second of compilation as numba-level copies, and LLVM inlines
# the calls anyway (the same time and bits: ``benchmarks/bench_kernels.py --baseline``)


@njit
def _vexp(x):
    """``exp(x)`` within 2.4 ulp for ``-707 < x <= 709``, 0 below (and for -inf): range
    reduction by ``n = rint(x / ln 2)``, the degree-13 Taylor polynomial on ``|r| <= 0.35``
    (remainder below 1e-17; Estrin's scheme), and ``2^n`` added to the exponent bits. The
    low part of ``n ln 2`` enters as a factor, not as a second subtraction, so that
    reassociation (``REASSOC_FLAGS``) cannot merge it into a rounded ``n ln 2``."""
    n = np.rint(x * _INV_LN2)
    r = x - n * _LN2_HI
    r2 = r * r
    r4 = r2 * r2
    # Estrin's scheme: a shorter dependency chain than Horner's (each step waits for this)
    p01 = 1.0 + r
    p23 = 0.5 + r * (1.0 / 6.0)
    p45 = 1.0 / 24.0 + r * (1.0 / 120.0)
    p67 = 1.0 / 720.0 + r * (1.0 / 5040.0)
    p89 = 1.0 / 40320.0 + r * (1.0 / 362880.0)
    p1011 = 1.0 / 3628800.0 + r * (1.0 / 39916800.0)
    p1213 = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
    p03 = p01 + r2 * p23
    p47 = p45 + r2 * p67
    p811 = p89 + r2 * p1011
    p = (p03 + r4 * p47) + (r4 * r4) * (p811 + r4 * p1213)
    c = n * _LN2_LO
    p = p * (1.0 - c + 0.5 * c * c)
    v = _as_float(_as_int(p) + (_as_int(n + 6755399441055744.0) << 52))
    return v if x > _VEXP_MIN else 0.0


@njit
def _vlog(x):
    """``log(x)`` within 2 ulp for normal ``x > 0``, ``-inf`` for 0: ``x = 2^e m`` with
    ``m`` in ``[sqrt(1/2), sqrt(2))`` and ``log m = 2 atanh((m - 1) / (m + 1))`` (series
    to ``s^23``, remainder below 1e-17). Needs ``error_model="numpy"`` to vectorise (the
    division)."""
    bits = _as_int(x)
    e = _as_float((bits >> 52) | 0x4330000000000000) - 4503599627370496.0 - 1023.0
    m = _as_float((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000)
    big = np.float64(m > 1.4142135623730951)
    m = m * (1.0 - 0.5 * big)
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    z2 = z * z
    z4 = z2 * z2
    q01 = 1.0 / 3.0 + z * (1.0 / 5.0)
    q23 = 1.0 / 7.0 + z * (1.0 / 9.0)
    q45 = 1.0 / 11.0 + z * (1.0 / 13.0)
    q67 = 1.0 / 15.0 + z * (1.0 / 17.0)
    q89 = 1.0 / 19.0 + z * (1.0 / 21.0)
    p = (q01 + z2 * q23) + z4 * ((q45 + z2 * q67) + z4 * (q89 + z2 * (1.0 / 23.0)))
    v = (e + big) * _LN2 + (2.0 * s + 2.0 * s * z * p)
    return v if x > 0.0 else -np.inf


# -- the recursions, each written once ------------------------------------------------


@njit(inline="always")
def _hmm_rows(mul, vecmat, emit, log_b, t_first, t_stop, first, alpha, scaled_b, row_max,
              log_c, gap, s, pi, A, pred):
    """The HMM forward over rows ``t_first … t_stop-1`` (``first``: row ``t_first`` starts
    a sequence, else it continues from row ``t_first - 1``): ``pred = pi`` or
    ``alpha[t-1] A``, the emission normalised into ``scaled_b[t]``, ``alpha[t] = pred *
    scaled_b[t]``, ``log_c[t] = log C_t``; adds ``sum_t (max_k log_b[t, k] - log C_t)``
    (the bound of ``exactness``) to ``gap[s]``. Called once per sequence (per step, its
    arguments would cost more than the step)."""
    K = pred.shape[0]
    # no meminfo: the rows passed per step cost no reference counting
    pred_v, log_b_v, scaled_b_v = _borrowed(pred), _borrowed(log_b), _borrowed(scaled_b)
    for t in range(t_first, t_stop):
        if first and t == t_first:
            for k in range(K):
                pred[k] = pi[k]
        else:
            vecmat(alpha, t - 1, A, pred)
        lc, m = emit(pred_v, log_b_v[t], scaled_b_v[t], row_max[t])
        log_c[t] = lc
        gap[s] += m - lc
        for k in range(K):
            alpha[t, k] = mul(pred[k], scaled_b[t, k])


#: rows between the upper-bound passes' checks against the scaled pass (:func:`_exceeds`)
_CHECK_ROWS = 16


@njit(inline="always")
def _check_rows(first, stop, tol):
    """Rows per call of a forward's row function: ``_CHECK_ROWS`` for an upper-bound pass
    (finite ``tol``), else the whole sequence ``first … stop-1``. One call site, so that the
    row function is inlined (compiled) once per kernel."""
    return _CHECK_ROWS if tol < np.inf else max(stop - first, 1)


@njit(inline="always")
def _exceeds(log_c, lower_log_c, probs, t, stop, excess, tol):
    """The upper-bound pass's check over rows ``t … stop-1``: ``(excess, lost)``, the running
    sum of ``log_c - lower_log_c`` and whether some row's prefix log-likelihood (that sum
    plus the log of its filtered mass ``probs``) exceeds the lower one by more than
    ``2 tol`` (``exactness.upper_certifies`` asks for ``tol`` at every row; the margin keeps
    the two decisions the same whatever their rounding)."""
    for u in range(t, stop):
        excess += log_c[u] - lower_log_c[u]
        total = 0.0
        for k in range(probs.shape[1]):
            total += probs[u, k]
        if not excess + np.log(total) <= 2.0 * tol:
            return excess, True
    return excess, False


@njit(inline="always")
def _zero_rows(x, first, stop, zero):
    """Rows ``first … stop-1`` of ``x`` set to ``zero``."""
    for t in range(first, stop):
        for k in range(x.shape[1]):
            x[t, k] = zero


def _hmm_forward(log_b, starts, ends, seqs, pi, A, lower_log_c, tol):
    """HMM forward over ``seqs``: forward variable (T, K), log C (T,), scaled emissions
    (T, K), per sequence the bound of :func:`_hmm_rows`; rows of the other sequences are
    ``zero``. A finite ``tol`` stops a sequence as in :func:`_hsmm_forward`."""
    T, K = log_b.shape
    alpha = _full(T, K, ar.zero)
    log_c = _full1(T, 0.0)
    scaled_b = _full(T, K, ar.zero)
    row_max = np.empty(T)
    ar.ahead(log_b, starts, ends, seqs, scaled_b, row_max)
    pred = np.empty(K)
    gap = _full1(starts.shape[0], 0.0)
    for si in range(seqs.shape[0]):
        s = seqs[si]
        rows = _check_rows(starts[s], ends[s], tol)
        excess = 0.0
        for t in range(starts[s], ends[s], rows):
            stop = min(t + rows, ends[s])
            _hmm_rows(ar.mul, ar.vecmat, ar.emit, log_b, t, stop, t == starts[s], alpha, scaled_b,
                      row_max, log_c, gap, s, pi, A, pred)
            if tol < np.inf:
                excess, lost = _exceeds(log_c, lower_log_c, alpha, t, stop, excess, tol)
                if lost:
                    gap[s] = np.inf
                    _zero_rows(scaled_b, stop, ends[s], ar.zero)  # its exponentials ahead
                    break
    return ar.forward_out(alpha, log_c, scaled_b, gap)


@njit(inline="always")
def _scaled_backward_row(a, A, i, nxt, trans):
    """``sum_j A[i, j] nxt[j]``, adding ``a A[i, j] nxt[j]`` to ``trans[i, j]``."""
    acc = 0.0
    for j in range(nxt.shape[0]):
        v = A[i, j] * nxt[j]
        acc += v
        trans[i, j] += a * v
    return acc


@njit(inline="always")
def _log_backward_row(a, A, i, nxt, trans):
    K = nxt.shape[0]
    acc = _lse_row(A[i], nxt, 0, K)
    if a > -np.inf:
        for j in range(K):
            trans[i, j] += np.exp(a + A[i, j] + nxt[j])
    return acc


def _hmm_backward(alpha, scaled_b, starts, ends, seqs, A):
    """HMM backward over ``seqs``: posteriors (T, K), transition counts (K, K), messages
    (T, K) (rows of the other sequences are zero / ``zero``). ``backward_row(a, A, i, nxt,
    trans)`` returns ``beta[t, i]`` and adds row i's transition counts."""
    T, K = alpha.shape
    gamma = _full(T, K, 0.0)
    beta = _full(T, K, ar.zero)
    trans = _full(K, K, 0.0)
    nxt = np.empty(K)
    for si in range(seqs.shape[0]):
        s = seqs[si]
        t1 = ends[s] - 1
        for k in range(K):
            beta[t1, k] = ar.one
            gamma[t1, k] = ar.lin(alpha[t1, k])
        for t in range(t1 - 1, starts[s] - 1, -1):
            for j in range(K):
                nxt[j] = ar.mul(scaled_b[t + 1, j], beta[t + 1, j])
            for i in range(K):
                a = alpha[t, i]
                acc = ar.backward_row(a, A, i, nxt, trans)
                beta[t, i] = acc
                gamma[t, i] = ar.lin(ar.mul(a, acc))
    return gamma, trans, beta


@njit(inline="always")
def _reach(hi_k, first, elapsed):
    """How many elapsed-duration cells of a state can hold mass ``elapsed`` steps after
    its sequence started (``first``) or at any step of a continued one: the cells beyond
    are exact zeros, so the shift skips them (the sums keep their bounds, so that their
    vectorised rounding stays as it was)."""
    return min(hi_k, elapsed + 1) if first else hi_k


#: the forward's shift runs over whole multiples of this many cells (two vectors of 8)
_SHIFT_CHUNK = 16


@njit(inline="always")
def _shift_top(reach, n):
    """The end of the forward's shift over cells ``1 … reach-1``, extended to whole
    ``_SHIFT_CHUNK``s (at most ``n``), so that its vectorised loop has no scalar tail: the
    extra cells stay what they were, zeros, since each is the continuation of a zero cell
    (not reached yet) or of the support's last cell (continuation 0)."""
    return min(n, 1 + (reach - 1 + _SHIFT_CHUNK - 1) // _SHIFT_CHUNK * _SHIFT_CHUNK)


#: a shortened sum still covers whole multiples of this many terms: a vectorised
#: reduction's main loop adds 4 x 8 terms per iteration at most (LLVM interleaves at most 4
#: vectors on x86, of at most 8 doubles), so the shortened loop's main part ends where the
#: nonzero terms do or later, each nonzero term lands in the accumulator it did with the
#: full bounds and every sum rounds as before (64 until issue 19: the same bits, more zeros)
_SUM_CHUNK = 32


@njit(inline="always")
def _sum_stop(first, stop, used):
    """The end of a sum over ``first … stop-1`` whose terms from ``used`` on are exact
    zeros: ``used`` rounded up to whole ``_SUM_CHUNK``s from ``first``, at most ``stop``."""
    n = max(used - first, 0)
    return min(stop, first + (n + _SUM_CHUNK - 1) // _SUM_CHUNK * _SUM_CHUNK)


@njit(inline="always")
def _hsmm_rows(mul, lin, vecmat, mass_hazard, emit, zero, log_b, t_first, t_stop, first, q,
               scaled_b, row_max, start, end, probs, log_c, gap, s, pi, A, hazard, ratio, lo,
               hi, mass, hm):
    """The explicit-duration forward over rows ``t_first … t_stop-1`` (``first``: row
    ``t_first`` starts a sequence, else it continues from row ``t_first - 1``), over
    (state, elapsed duration).

    ``q[k, d]`` (K, D), the predicted variable before step t's emission, is updated in
    place, one pass per step (the previous emission ``scaled_b[t-1]`` is folded into the
    shift); ``start[t]`` gets the segment-start mass (``pi`` or ``end[t-1] A``),
    ``scaled_b[t]`` the normalised emission (linear: from its exponentials of
    :func:`_exps_ahead` and ``row_max[t]``), ``end[t]`` the mass of segments ending at t,
    ``probs[t]`` the filtered state probs, ``log_c[t]`` log C_t; ``mass``/``hm`` are
    scratch (K,). Only ``d < hi[k]`` carries mass and only ``lo[k] <= d`` can end, so the
    loops run over that support. Adds ``sum_t (max_k log_b[t, k] - log C_t)`` (the bound of
    ``exactness``) to ``gap[s]``. Called once per sequence, like :func:`_hmm_rows`.
    """
    K, D = q.shape
    mass_v, log_b_v, scaled_b_v = _borrowed(mass), _borrowed(log_b), _borrowed(scaled_b)
    for t in range(t_first, t_stop):
        if first and t == t_first:
            for k in range(K):
                start[t, k] = pi[k]
                q[k, 0] = pi[k]
                for d in range(1, hi[k]):
                    q[k, d] = zero
        else:
            vecmat(end, t - 1, A, start[t])
            for k in range(K):
                c = scaled_b[t - 1, k]
                q_k = q[k]
                ratio_k = ratio[k]
                # in place, from the top: one array, no aliasing, vectorises
                for d in range(_shift_top(_reach(hi[k], first, t - t_first), D) - 1, 0, -1):
                    q_k[d] = mul(mul(q_k[d - 1], c), ratio_k[d - 1])
                q_k[0] = start[t, k]
        for k in range(K):
            reach = _reach(hi[k], first, t - t_first)
            mass[k], hm[k] = mass_hazard(q[k], hazard[k], lo[k], _sum_stop(0, hi[k], reach))
        lc, m = emit(mass_v, log_b_v[t], scaled_b_v[t], row_max[t])
        log_c[t] = lc
        gap[s] += m - lc
        for k in range(K):
            b = scaled_b[t, k]
            end[t, k] = mul(hm[k], b)
            probs[t, k] = lin(mul(mass[k], b))


def _hsmm_forward(log_b, starts, ends, seqs, pi, A, hazard, ratio, lo, hi, lower_log_c, tol):
    """Explicit-duration forward over ``seqs`` (:func:`_hsmm_rows`): filtered state probs
    (T, K), log C (T,), scaled emissions (T, K), segment start and end masses (T, K), all
    scaled by the forward normalisers, and per sequence the bound.

    With a finite ``tol`` (the upper-bound pass), a sequence runs ``_CHECK_ROWS`` rows at a
    time and stops at the first row whose prefix log-likelihood exceeds ``lower_log_c``'s
    by more than ``2 tol`` (:func:`_exceeds`): it cannot be certified any more, so its
    bound is set to ``inf`` and its later rows stay zero."""
    T, K = log_b.shape
    D = hazard.shape[1]
    probs = _full(T, K, 0.0)
    log_c = _full1(T, 0.0)
    scaled_b = _full(T, K, ar.zero)
    start = _full(T, K, ar.zero)
    end = _full(T, K, ar.zero)
    q = _full(K, D, ar.zero)
    mass = np.empty(K)
    hm = np.empty(K)
    gap = _full1(starts.shape[0], 0.0)
    row_max = np.empty(T)
    _exps_ahead(log_b, starts, ends, seqs, scaled_b, row_max)
    for si in range(seqs.shape[0]):
        s = seqs[si]
        rows = _check_rows(starts[s], ends[s], tol)
        excess = 0.0
        for t in range(starts[s], ends[s], rows):
            stop = min(t + rows, ends[s])
            _hsmm_rows(ar.mul, ar.lin, ar.vecmat, ar.mass_hazard, ar.emit, ar.zero, log_b, t,
                       stop,
                       t == starts[s], q, scaled_b, row_max, start, end, probs, log_c, gap,
                       s, pi, A, hazard, ratio, lo, hi, mass, hm)
            if tol < np.inf:
                excess, lost = _exceeds(log_c, lower_log_c, probs, t, stop, excess, tol)
                if lost:
                    gap[s] = np.inf
                    _zero_rows(scaled_b, stop, ends[s], ar.zero)  # its exponentials ahead
                    break
    return probs, log_c, scaled_b, start, end, gap


def _hsmm_backward(scaled_b, start, end, starts, ends, seqs, A, pmf, final, final_scale,
                   lo, hi):
    """Explicit-duration backward with segment posteriors, over the sequences ``seqs``
    (rows of the others are zero / ``zero``).

    ``Q[k, u - t0]`` is the scaled emission product of a segment of k over t … u (held by
    its end frame ``u``, so that a step multiplies the running products in place instead of
    shifting them; ``one`` starts a segment at t). A sequence's final segment of observed
    length d weighs ``final[k, d-1] * final_scale[s]``: the survival with scale 1
    (right-censored), or the pmf over the forward probability that a segment ends at the
    last frame (complete). Returns state posteriors (T, K), segment-start backward
    messages (T, K), expected counts of non-final segments (K, D), of final segments by
    observed length (K, D), of transitions (K, K), and per sequence the largest
    segment-end message or final-segment scale (``exactness`` bounds the backward
    messages with it). Durations outside ``[lo[k], hi[k]]`` are skipped.
    """
    T, K = scaled_b.shape
    D = pmf.shape[1]
    bend = _full(K, T + D, ar.zero)  # bend[k, t]: backward message after a segment ends at t
    bstart = _full(T, K, ar.zero)
    gamma = _full(T, K, 0.0)
    dur = _full(K, D, 0.0)
    cens = _full(K, D, 0.0)
    trans = _full(K, K, 0.0)
    longest = 0
    for si in range(seqs.shape[0]):
        longest = max(longest, ends[seqs[si]] - starts[seqs[si]])
    Q = np.empty((K, longest + D))
    terms = np.empty(D + 1)
    largest_bend = _full1(starts.shape[0], 0.0)
    # no meminfo: the row slices passed per step cost no reference counting
    Q_v, bend_v, pmf_v, dur_v = _borrowed(Q), _borrowed(bend), _borrowed(pmf), _borrowed(dur)
    for si in range(seqs.shape[0]):
        s = seqs[si]
        t0 = starts[s]
        t1 = ends[s]
        for k in range(K):  # products of segments running past the sequence end: zero
            for u in range(t1 - t0, t1 - t0 + D):
                Q[k, u] = ar.zero
        bend_max = final_scale[s]
        for t in range(t1 - 1, t0 - 1, -1):
            for k in range(K):
                if t == t1 - 1:
                    bend[k, t] = ar.zero  # the final segment is censored (handled below)
                else:
                    acc = ar.dot(A[k], bstart[t + 1], 0, K)
                    bend[k, t] = acc
                    if not acc <= bend_max:  # NaN or inf propagate
                        bend_max = acc
            n_fin = t1 - t  # duration of a segment from t to the sequence end
            for k in range(K):
                h_k = hi[k]
                Q[k, t - t0] = ar.one
                has_fin = n_fin <= h_k
                fin_k = final[k, n_fin - 1] if has_fin else ar.zero
                st = start[t, k]
                u = t - t0
                first = lo[k] - 1
                stop = _sum_stop(first, h_k, n_fin - 1)
                bstart[t, k], fin = ar.segments(
                    Q_v[k, u : u + D], Q_v[k, u + first : u + stop], scaled_b[t, k],
                    pmf_v[k, first:stop], bend_v[k, t + first : t + stop],
                    dur_v[k, first:stop], st, first, min(h_k, n_fin), n_fin - 1, has_fin,
                    fin_k, final_scale[s], terms)
                if has_fin:
                    cens[k, n_fin - 1] += ar.count(st, fin)
        largest_bend[s] = bend_max
        # transitions and state posteriors: gamma_t = sum_{t'<=t} starts - sum_{t'<t} ends
        for t in range(t0 + 1, t1):
            for j in range(K):
                e = end[t - 1, j]
                if e != ar.zero:
                    for k in range(K):
                        trans[j, k] += ar.lin(ar.mul(ar.mul(e, A[j, k]), bstart[t, k]))
        for k in range(K):
            g = 0.0
            for t in range(t0, t1):
                g += ar.lin(ar.mul(start[t, k], bstart[t, k]))
                if t > t0:
                    g -= ar.lin(ar.mul(end[t - 1, k], bend[k, t - 1]))
                gamma[t, k] = g if g > 0.0 else 0.0
    return ar.backward_out(gamma, bstart, dur, cens, trans, largest_bend, start, starts, ends,
                           seqs)


# -- the exact HSMM forward: linear cells on a log reference per state -----------------

#: a state's sum below this (its cells relative to its reference) is recomputed from the
#: cells' logs (the state is rebased, or its end mass taken in log space)
_REF_LOW = np.exp(-600.0)
#: a segment starting more than this many nats above its state's reference raises it
_REF_HIGH = 50.0


@njit(inline="always")
def _order_key(x):
    """An int64 whose signed order is the double ``x``'s (``-inf`` included; its own
    inverse on the bits): an integer maximum vectorises, a floating one does not."""
    bits = _as_int(x)
    return bits ^ ((bits >> 63) & 0x7FFFFFFFFFFFFFFF)


@njit(inline="always")
def _log_cells_max(B, log_x, k, t, first, stop):
    """``max_d B[k, t - d] + log_x[k, d]`` over ``first <= d < stop`` (``-inf`` if empty):
    the largest log cell of state k (``log_x``: the log survival) or segment end (the
    log-pmf), relative to the state's reference plus its raises. Rows by 2-d indexing,
    here and below: a row view per state and step would cost more than the loops."""
    m = _order_key(-np.inf)
    for d in range(first, stop):
        key = _order_key(B[k, t - d] + log_x[k, d])
        m = key if key > m else m
    return _as_float(m ^ ((m >> 63) & 0x7FFFFFFFFFFFFFFF))


@njit(inline="always")
def _hsmm_forward_ref(log_b, starts, ends, seqs, pi, A, hazard, ratio, log_surv, logpmf, lo,
                      hi, low, high):
    """The explicit-duration forward of :func:`_hsmm_rows` (the same quantities, filtered
    and normalised per step), exact far from the data without a log per cell.

    Each state k has a log reference ``ref[k]`` and keeps its (state, elapsed) cells
    linear relative to it (``w``: the scaled pass's arithmetic, a product by the
    continuation per step and sums with the hazard; the step's emission goes into
    ``ref``). A cell below ``4.3 * 2.2e-308`` of the reference is lost (flushed to 0), and
    a lost cell only shrinks relative to the reference, so every linear sum is exact to
    ``n * 4.3 * 2.2e-308 * exp(high)`` over its value while it is at least ``low``. The
    logs of the cells are kept without a pass per step: a segment's log start relative to
    the reference at its start (``B[k, t]``, plus the raises ``R[k]`` since) and the log
    survival give every cell, and the log-pmf every segment end. A state whose sum falls
    below ``low`` is rebased from them (its largest cell becomes 1); an end mass below
    ``low`` is taken from them in log space; a new segment more than ``high`` above the
    reference raises it (``R``). States combine in log space (the normaliser, the
    segment starts) with :func:`_vexp` and :func:`_vlog`. Returns filtered state probs
    (T, K), log C (T,), the logs of the scaled emissions, segment start and end masses
    (T, K), and the numbers of rebases, log-space end masses and raises."""
    T, K = log_b.shape
    D = hazard.shape[1]
    log_A = np.empty((K, K))
    for j in range(K):
        for k in range(K):
            log_A[j, k] = np.log(A[j, k])
    probs = _full(T, K, 0.0)
    log_c = _full1(T, 0.0)
    lsb = _full(T, K, -np.inf)
    ls = _full(T, K, -np.inf)
    le = _full(T, K, -np.inf)
    w = _full(K, D, 0.0)
    B = _full(K, T, -np.inf)
    R = _full1(K, 0.0)
    born = np.zeros(K, dtype=np.int64)  # cells of segments started before are zero
    ref = np.empty(K)
    sw = np.empty(K)
    hm = np.empty(K)
    hoff = np.empty(K)
    e = np.empty(K)
    col = np.empty(K)
    grow = np.empty(K)
    w0 = np.empty(K)
    events = np.zeros(3, dtype=np.int64)
    for si in range(seqs.shape[0]):
        s = seqs[si]
        t0 = starts[s]
        t1 = ends[s]
        for t in range(t0, t1):
            if t == t0:
                for k in range(K):
                    ref[k] = np.log(pi[k]) if pi[k] > 0.0 else -np.inf
                    ls[t, k] = ref[k]
                    B[k, t] = 0.0 if pi[k] > 0.0 else -np.inf
                    R[k] = 0.0
                    born[k] = t
                    w0[k] = 1.0
                    grow[k] = 0.0
            else:
                for k in range(K):
                    grow[k] = ls[t, k] - ref[k] if ls[t, k] > -np.inf else -np.inf
                    # exp(grow) from the last step's sum and largest term (col, e): one
                    # exp instead of a log and an exp on the path from step to step
                    w0[k] = e[k] * _vexp(min(col[k] - ref[k], high))
            for k in range(K):
                sw[k] = 0.0
                hm[k] = 0.0
                hoff[k] = 0.0
                g = grow[k]
                scale = 1.0
                if g > high:  # also a state that held nothing (ref -inf)
                    events[2] += 1
                    if ref[k] > -np.inf:
                        scale = _vexp(-g)
                        R[k] += g
                    else:
                        born[k] = t
                    ref[k] = ls[t, k]
                    w0[k] = 1.0
                    g = 0.0
                elif ref[k] == -np.inf:
                    continue
                B[k, t] = g + R[k]
                n = min(hi[k], t - born[k] + 1)
                a = 0.0
                b = 0.0
                for d in range(n - 1, 0, -1):  # the shift and both sums, in one pass
                    v = w[k, d - 1] * ratio[k, d - 1] * scale
                    v = v if v >= _TINY else 0.0  # lost cells flushed: no subnormals
                    w[k, d] = v
                    a += v
                    b += v * hazard[k, d]
                w[k, 0] = w0[k]
                a += w0[k]
                b += w0[k] * hazard[k, 0]
                if not a >= low:
                    events[0] += 1
                    m = _log_cells_max(B, log_surv, k, t, 0, n) - R[k]
                    ref[k] += m
                    if m == -np.inf:
                        continue
                    R[k] += m
                    a = 0.0
                    b = 0.0
                    for d in range(n):  # B relative to the new reference: R back to 0
                        B[k, t - d] -= R[k]
                        v = _vexp(B[k, t - d] + log_surv[k, d])
                        w[k, d] = v
                        a += v
                        b += v * hazard[k, d]
                    R[k] = 0.0
                sw[k] = a
                if b >= low:
                    hm[k] = b
                else:
                    events[1] += 1
                    m = _log_cells_max(B, logpmf, k, t, lo[k] - 1, n)
                    if m > -np.inf:
                        acc = 0.0
                        for d in range(lo[k] - 1, n):
                            acc += _vexp(B[k, t - d] + logpmf[k, d] - m)
                        hm[k] = 1.0
                        hoff[k] = m + np.log(acc) - R[k]
            top = -np.inf
            for k in range(K):
                if sw[k] > 0.0 and ref[k] + log_b[t, k] > top:
                    top = ref[k] + log_b[t, k]
            c = 0.0
            for k in range(K):
                e[k] = sw[k] * _vexp(ref[k] + log_b[t, k] - top)
                c += e[k]
            lc = top + np.log(c)
            log_c[t] = lc
            inv = 1.0 / c
            for k in range(K):
                probs[t, k] = e[k] * inv
                lsb[t, k] = log_b[t, k] - lc
                ref[k] += lsb[t, k]
                le[t, k] = ref[k] + hoff[k] + _vlog(hm[k])
            if t + 1 < t1:
                for k in range(K):
                    col[k] = -np.inf
                for j in range(K):
                    for k in range(K):
                        v = le[t, j] + log_A[j, k]
                        col[k] = v if v > col[k] else col[k]
                for k in range(K):
                    e[k] = 0.0
                    if col[k] == -np.inf:
                        col[k] = 0.0  # no start: every term below is exp(-inf) = 0
                for j in range(K):
                    for k in range(K):
                        e[k] += _vexp(le[t, j] + log_A[j, k] - col[k])
                for k in range(K):
                    ls[t + 1, k] = col[k] + _vlog(e[k])
    return probs, log_c, lsb, ls, le, events


# -- the compiled kernels: each recursion in each arithmetic --------------------------


@njit(inline="always")
def _forward_out(alpha, log_c, scaled_b, gap):
    """What the linear arithmetics' HMM forward returns: its outputs."""
    return alpha, log_c, scaled_b, gap


@njit(inline="always")
def _log_forward_out(la, log_c, lsb, gap):
    """What the log-space HMM forward returns: filtered probs (T, K), log C (T,), their
    logs (T, K) and the log scaled emissions (T, K)."""
    probs = np.empty(la.shape)
    for t in range(la.shape[0]):  # a loop, not an array expression (compiles faster)
        for k in range(la.shape[1]):
            probs[t, k] = np.exp(la[t, k])
    return probs, log_c, la, lsb


@njit(inline="always")
def _backward_out(gamma, bstart, dur, cens, trans, largest_bend, start, starts, ends, seqs):
    """What the scaled HSMM backward returns: its outputs."""
    return gamma, bstart, dur, cens, trans, largest_bend


@njit(inline="always")
def _log_backward_out(gamma, lbstart, dur, cens, trans, largest_bend, ls, starts, ends,
                      seqs):
    """What the log-space HSMM backward returns: state posteriors (T, K), posterior
    segment starts (T, K) (from the log segment starts ``ls`` of the forward), log
    segment-start messages (T, K), duration, final-segment and transition counts."""
    start_probs = _full(gamma.shape[0], gamma.shape[1], 0.0)
    for si in range(seqs.shape[0]):
        for t in range(starts[seqs[si]], ends[seqs[si]]):
            for k in range(gamma.shape[1]):
                start_probs[t, k] = np.exp(ls[t, k] + lbstart[t, k])
    return gamma, start_probs, lbstart, dur, cens, trans


def _arithmetic(name, **functions):
    """A module holding one arithmetic (``mul``, ``lin``, ..., ``zero``, ``one``): the
    global ``ar`` of a recursion compiled by :func:`_specialised`."""
    module = ModuleType(f"{__name__}.{name}")
    module.__dict__.update(functions)
    return module


_SCALED = _arithmetic(
    "scaled", mul=_mul, lin=_lin, vecmat=_vecmat, mass_hazard=_mass_hazard, ahead=_exps_ahead,
    emit=_normalise, dot=_dot, segments=_segments, count=_count,
    backward_row=_scaled_backward_row, forward_out=_forward_out, backward_out=_backward_out,
    zero=0.0, one=1.0)
_UPPER = _arithmetic(
    "upper", mul=_mul_up, lin=_lin, vecmat=_vecmat_up, mass_hazard=_mass_hazard_up,
    ahead=_exps_ahead, emit=_normalise_up, forward_out=_forward_out, zero=0.0)
_LOG = _arithmetic(
    "log", mul=_log_mul, lin=_exp, vecmat=_log_vecmat, mass_hazard=_log_mass_hazard,
    ahead=_no_exps_ahead, emit=_log_emit_row, dot=_lse_row, segments=_log_segments,
    count=_log_count, backward_row=_log_backward_row, forward_out=_log_forward_out,
    backward_out=_log_backward_out, zero=-np.inf, one=0.0)
#: the arithmetic the recursions' source refers to (:func:`_specialised` binds each kernel's)
ar = _SCALED


def _specialised(recursion, name, arithmetic, doc, **options):
    """``recursion``'s code with ``arithmetic`` as its global ``ar``, compiled as the kernel
    ``name`` (``njit(cache=True, **options)``). A kernel whose whole body is the recursion
    compiles faster than one that inlines it: numba copies an inlined function's IR with its
    whole scope per block (up to 0.4 s per recursion)."""
    function = FunctionType(recursion.__code__, dict(recursion.__globals__, ar=arithmetic),
                            name)
    function.__qualname__ = name
    function.__doc__ = doc
    return njit(cache=True, **options)(function)


#: the bounds of an upper-bound pass that never stops (the scaled pass's)
_NO_LOWER = np.empty(0)
_hmm_forward_scaled = _specialised(
    _hmm_forward, "_hmm_forward_scaled", _SCALED,
    "Scaled HMM forward over ``seqs`` (:func:`_hmm_forward`).")


def hmm_forward(log_b, starts, ends, pi, A):
    """Scaled forward: filtered probs (T, K), log C (T,), scaled emissions (T, K), and per
    sequence ``sum_t (max_k log_b[t, k] - log C_t)`` (the bound of ``exactness``)."""
    return _hmm_forward_scaled(log_b, starts, ends, np.arange(starts.shape[0]), pi, A,
                               _NO_LOWER, np.inf)


hmm_forward_up = _specialised(
    _hmm_forward, "hmm_forward_up", _UPPER,
    """:func:`hmm_forward` over ``seqs`` in the upper-bound arithmetic (see
    :func:`hsmm_forward_up`, also for the early stop).""")
_hmm_forward_in_logs = _specialised(
    _hmm_forward, "_hmm_forward_in_logs", _LOG,
    "Log-space HMM forward over ``seqs`` (:func:`_hmm_forward`, :func:`_log_forward_out`).")


def hmm_forward_log(log_b, starts, ends, seqs, log_pi, log_A):
    """Log-space HMM forward over ``seqs``: filtered probs (T, K), log C (T,), their logs
    (T, K) and the log scaled emissions (T, K)."""
    return _hmm_forward_in_logs(log_b, starts, ends, seqs, log_pi, log_A, _NO_LOWER, np.inf)


hmm_backward = _specialised(
    _hmm_backward, "hmm_backward", _SCALED,
    """Scaled backward over the sequences ``seqs``: posteriors (T, K), transition counts
    (K, K), messages (T, K) (rows of the other sequences are zero).""")
hmm_backward_log = _specialised(
    _hmm_backward, "hmm_backward_log", _LOG,
    """Log-space HMM backward over ``seqs`` (``alpha``, ``scaled_b``: their logs):
    posteriors (T, K), transition counts (K, K), log messages (T, K).""")


@njit(cache=True)
def hmm_filter_step_log(log_probs, first, log_b_row, log_pi, log_A):
    """One exact HMM filter step in log space (:func:`_hmm_rows` over one row): new log
    probs (K,), state probs (K,), log-likelihood increment."""
    K = log_probs.shape[0]
    buf = np.empty((7, K))  # one allocation for the scratch rows (a step is microseconds)
    alpha = buf[0:2]  # row 0: the previous step, row 1: this one
    log_b = buf[2:4]
    for k in range(K):  # loops, not slice assignments (their broadcast checks compile slowly)
        alpha[0, k] = log_probs[k]
        log_b[1, k] = log_b_row[k]
    small = _full1(np.int64(3), 0.0)  # log C of both rows, the (unused) bound
    _hmm_rows(_log_mul, _log_vecmat, _log_emit_row, log_b, 1, 2, first, alpha, buf[4:6],
              small, small[0:2], small[2:3], 0, log_pi, log_A, buf[6])
    new = np.empty(K)
    probs = np.empty(K)
    for k in range(K):  # loops, not array expressions (they compile slowly)
        new[k] = alpha[1, k]
        probs[k] = np.exp(new[k])
    return new, probs, small[1]


_hsmm_forward_scaled = _specialised(
    _hsmm_forward, "_hsmm_forward_scaled", _SCALED,
    "Scaled explicit-duration forward over ``seqs`` (:func:`_hsmm_forward`).",
    fastmath=REASSOC_FLAGS, error_model="numpy")
def hsmm_forward(log_b, starts, ends, pi, A, hazard, ratio, lo, hi):
    """Scaled explicit-duration forward (:func:`_hsmm_forward` over every sequence)."""
    return _hsmm_forward_scaled(log_b, starts, ends, np.arange(starts.shape[0]), pi, A,
                                hazard, ratio, lo, hi, _NO_LOWER, np.inf)


hsmm_forward_up = _specialised(
    _hsmm_forward, "hsmm_forward_up", _UPPER,
    """:func:`hsmm_forward` over ``seqs`` in the upper-bound arithmetic (``hazard`` and
    ``ratio`` raised to at least ``_TINY`` where nonzero): every output times the
    product of its normalisers bounds the exact quantity from above. A sequence stops
    (its bound ``inf``) once its prefix likelihood exceeds that of ``lower_log_c`` (the
    scaled pass's normalisers) by more than ``2 tol`` (``tol = inf``: never).""",
    fastmath=REASSOC_FLAGS, error_model="numpy")


@njit(cache=True, fastmath=REASSOC_FLAGS, error_model="numpy")
def hsmm_forward_log(log_b, starts, ends, seqs, pi, A, hazard, ratio, log_surv, logpmf, lo,
                     hi):
    """Exact explicit-duration forward over ``seqs`` (:func:`_hsmm_forward_ref`): filtered
    state probs (T, K), log C (T,), the logs of the scaled emissions, segment start and
    end masses (T, K) of :func:`hsmm_forward`, and the numbers of rebases, log-space end
    masses and raises (3,)."""
    return _hsmm_forward_ref(log_b, starts, ends, seqs, pi, A, hazard, ratio, log_surv,
                             logpmf, lo, hi, _REF_LOW, _REF_HIGH)


hsmm_backward = _specialised(
    _hsmm_backward, "hsmm_backward", _SCALED,
    "Scaled explicit-duration backward (:func:`_hsmm_backward`).",
    fastmath=REASSOC_FLAGS, error_model="numpy")
hsmm_backward_log = _specialised(
    _hsmm_backward, "hsmm_backward_log", _LOG,
    """Log-space :func:`hsmm_backward` over ``seqs`` (inputs from :func:`hsmm_forward_log`:
    ``scaled_b``, ``start``, ``end`` their logs): state posteriors (T, K), posterior segment
    starts (T, K), log segment-start messages (T, K), duration, final-segment and
    transition counts (:func:`_log_backward_out`).""")


@njit(cache=True)
def hsmm_filter_step_log(log_probs, first, log_b_row, log_pi, log_A, log_h, log_r, lo, hi):
    """One exact HSMM filter step in log space over (state, elapsed) (:func:`_hsmm_rows`
    over one row): new log probs (K, D), state probs (K,), log-likelihood increment.
    ``log_probs`` is the filtered variable (emission included), so the shift multiplies
    by one and the segment ends are read from it (the step's own ending mass is not
    needed: its hazard range is left empty, ``lo = hi + 1``)."""
    K, D = log_probs.shape
    q = log_probs.copy()
    buf = _full(np.int64(12), K, 0.0)  # one allocation for the scratch rows (a step is µs)
    lsb = buf[0:2]  # row 0: log 1, row 1: this step's normalised emission
    lend = buf[2:4]
    if not first:
        for j in range(K):
            lend[0, j] = _lse_row(log_probs[j], log_h[j], lo[j] - 1, hi[j])
    log_b = buf[4:6]
    no_end = np.empty(K, dtype=hi.dtype)  # an empty hazard range: lo = hi + 1
    for k in range(K):  # loops, not array expressions (their broadcast checks compile slowly)
        log_b[1, k] = log_b_row[k]
        no_end[k] = hi[k] + 1
    probs = buf[8:10]
    small = _full1(np.int64(3), 0.0)  # log C of both rows, the (unused) bound
    _hsmm_rows(_log_mul, _exp, _log_vecmat, _log_mass_hazard, _log_emit_row, -np.inf, log_b,
               1, 2, first, q, lsb, small, buf[6:8], lend, probs, small[0:2], small[2:3], 0,
               log_pi, log_A, log_h, log_r, no_end, hi, buf[10], buf[11])
    for k in range(K):
        for d in range(hi[k]):
            q[k, d] += lsb[1, k]
    return q, probs[1].copy(), small[1]


# -- Viterbi and the Gaussian log-density (one arithmetic each) ------------------------


@njit(inline="always")
def _best_predecessor(V, i, log_A, k):
    """``(max_j V[i, j] + log_A[j, k], argmax)``: the max-plus ``vecmat`` of Viterbi."""
    best = -np.inf
    arg = 0
    for j in range(V.shape[1]):
        v = V[i, j] + log_A[j, k]
        if v > best:
            best = v
            arg = j
    return best, arg


@njit(cache=True)
def hmm_viterbi(log_b, starts, ends, log_pi, log_A):
    """Most probable state path (T,) and its log-probability per sequence."""
    T, K = log_b.shape
    path = np.empty(T, dtype=np.int64)
    score = np.empty(starts.shape[0])
    delta = np.empty((T, K))
    back = np.zeros((T, K), dtype=np.int64)
    for s in range(starts.shape[0]):
        t0 = starts[s]
        t1 = ends[s]
        for k in range(K):
            delta[t0, k] = log_pi[k] + log_b[t0, k]
        for t in range(t0 + 1, t1):
            for k in range(K):
                best, arg = _best_predecessor(delta, t - 1, log_A, k)
                delta[t, k] = best + log_b[t, k]
                back[t, k] = arg
        best = -np.inf
        arg = 0
        for k in range(K):
            if delta[t1 - 1, k] > best:
                best = delta[t1 - 1, k]
                arg = k
        score[s] = best
        path[t1 - 1] = arg
        for t in range(t1 - 1, t0, -1):
            path[t - 1] = back[t, path[t]]
    return path, score


@njit(cache=True)
def hsmm_viterbi(log_b, starts, ends, log_pi, log_A, logpmf, logsurv, hi):
    """Most probable segmentation (state path (T,)); the final segment weighs ``logsurv``
    (the log survival: right-censored, or the log-pmf: complete). Durations beyond
    ``hi[k]`` are impossible and skipped."""
    T, K = log_b.shape
    path = np.empty(T, dtype=np.int64)
    score = np.empty(starts.shape[0])
    vstart = np.empty((T, K))
    vend = np.empty((T, K))
    arg_prev = np.zeros((T, K), dtype=np.int64)
    arg_dur = np.zeros((T, K), dtype=np.int64)
    for s in range(starts.shape[0]):
        t0 = starts[s]
        t1 = ends[s]
        fin_best = -np.inf
        fin_k = 0
        fin_d = 1
        for t in range(t0, t1):
            for k in range(K):
                if t == t0:
                    vstart[t, k] = log_pi[k]
                else:
                    vstart[t, k], arg_prev[t, k] = _best_predecessor(vend, t - 1, log_A, k)
            for k in range(K):
                best = -np.inf
                arg = 1
                emit = 0.0
                dmax = min(hi[k], t - t0 + 1)
                for d in range(1, dmax + 1):
                    emit += log_b[t - d + 1, k]
                    base = vstart[t - d + 1, k] + emit
                    v = base + logpmf[k, d - 1]
                    if v > best:
                        best = v
                        arg = d
                    if t == t1 - 1:
                        w = base + logsurv[k, d - 1]
                        if w > fin_best:
                            fin_best = w
                            fin_k = k
                            fin_d = d
                vend[t, k] = best
                arg_dur[t, k] = arg
        score[s] = fin_best
        k = fin_k
        d = fin_d
        t = t1 - 1
        while True:
            for u in range(t - d + 1, t + 1):
                path[u] = k
            seg_start = t - d + 1
            if seg_start == t0:
                break
            j = arg_prev[seg_start, k]
            t = seg_start - 1
            k = j
            d = arg_dur[t, k]
    return path, score


@njit(cache=True, fastmath=REASSOC_FLAGS, error_model="numpy")
def gaussian_log_density(X, means, chol):
    """Log-density (T, K) of each row of X under N(means[k], chol[k] chol[k]^T), by forward
    substitution with the lower Cholesky factors; the innermost loop runs over time so
    that it vectorises."""
    T, D = X.shape
    K = means.shape[0]
    out = np.empty((T, K))
    XT = np.empty((D, T))  # X transposed by a loop (np.ascontiguousarray compiles slowly)
    for t in range(T):
        for i in range(D):
            XT[i, t] = X[t, i]
    Z = np.empty((D, T))
    q = np.empty(T)
    c0 = -0.5 * D * np.log(2.0 * np.pi)
    for k in range(K):
        L = chol[k]
        mu = means[k]
        half_log_det = 0.0
        for i in range(D):
            half_log_det += np.log(L[i, i])
        for t in range(T):
            q[t] = 0.0
        for i in range(D):
            zi = Z[i]
            m = mu[i]
            xi = XT[i]
            for t in range(T):
                zi[t] = xi[t] - m
            for j in range(i):
                lij = L[i, j]
                zj = Z[j]
                for t in range(T):
                    zi[t] -= lij * zj[t]
            inv = 1.0 / L[i, i]
            for t in range(T):
                v = zi[t] * inv
                zi[t] = v
                q[t] += v * v
        c = c0 - half_log_det
        for t in range(T):
            out[t, k] = c - 0.5 * q[t]
    return out
