"""When the fast (scaled) inference passes can be trusted, and the exact fallback.

The fast kernels are scaled recursions (one normaliser ``C_t`` per step, every scaled
quantity at most 1); the only way they lose a reachable
path is underflow, and each of the at most ``n = K * (max_duration + K + 3)`` products of
a step loses less than the smallest normal double (2.2e-308) that way. Such a loss at
step t changes the likelihood (and posteriors) by at most that much times the scaled
backward message, which is bounded by ``exp(G)``, ``G = sum_t (max_k log b_t(k) - log
C_t)`` over the sequence (a path can do no better than the best state at every frame),
and, for a complete final segment, divided by ``Z``, the forward probability that a
segment ends at the last frame. A sequence with ``G - log Z`` above
``log(EXACT_RTOL / (2.2e-308 * n * T_s))`` (about 660 nats) is not certified by this
bound; for posteriors its scaled backward pass can still certify it (the largest backward
message of any cell, bounded from the pass, replaces ``exp(G)``: see
:func:`backward_certifies`); for forward-only calls an upper-bound pass can (the
scaled pass with underflow raised to the smallest normal: :func:`upper_certifies`).
Sequences none of them certifies are recomputed with the exact kernels, which cannot
lose a path (the HSMM forward keeps its cells linear on a log reference per state and
rebases a state from its cells' logs where a linear sum could lose mass:
``_kernels.hsmm_forward_log``; the others run in log space); all others are exact to
``EXACT_RTOL`` relative from the scaled pass. The
online filter (``inference.filter_step``) does not know the future, so it always runs in
log space (its state carries log probabilities).

:func:`hmm_forward`, :func:`hsmm_forward`, :func:`hmm_forward_backward` and
:func:`hsmm_forward_backward` are the passes ``inference`` runs: each certifies the scaled
kernels' result per sequence and recomputes the uncertified sequences exactly.
"""

import functools
import math
import weakref
from typing import NamedTuple

import numpy as np

from hsmm_study.models import _kernels
from hsmm_study.models.durations import duration_support, hazard, log_hazard, log_survival

#: relative error bound below which a scaled (fast) pass is accepted as exact
EXACT_RTOL = 1e-12
_LOG_DBL_MIN = math.log(np.finfo(float).tiny)


class DurationConstants:
    """A log-pmf's hazard and continuation (linear, for the scaled kernels; in log space
    on first use, for the exact kernels) and its support ``lo``/``hi``. Shared by the calls
    that reuse them (:func:`params_duration_constants`): nothing writes to them."""

    def __init__(self, logpmf: np.ndarray):
        self.logpmf = logpmf
        h, r = hazard(logpmf)
        self.hazard, self.continuation = np.ascontiguousarray(h), np.ascontiguousarray(r)
        self.lo, self.hi = duration_support(logpmf)

    @functools.cached_property
    def _log_pair(self) -> tuple[np.ndarray, np.ndarray]:
        log_h, log_r = log_hazard(self.logpmf)
        return np.ascontiguousarray(log_h), np.ascontiguousarray(log_r)

    @functools.cached_property
    def upper_pair(self) -> tuple[np.ndarray, np.ndarray]:
        """Hazard and continuation raised to at least the smallest normal double where
        nonzero: upper bounds of the exact values, for the upper-bound pass."""
        tiny = np.finfo(float).tiny
        return tuple(np.ascontiguousarray(np.where(np.isfinite(log_x), np.maximum(x, tiny), 0.0))
                     for x, log_x in ((self.hazard, self.log_hazard),
                                      (self.continuation, self.log_continuation)))

    @functools.cached_property
    def log_survival(self) -> np.ndarray:
        """``log S_k(d)`` (K, max_duration), for the exact forward and the censored final
        segment."""
        return read_only(log_survival(self.logpmf))

    @property
    def log_hazard(self) -> np.ndarray:
        return self._log_pair[0]

    @property
    def log_continuation(self) -> np.ndarray:
        return self._log_pair[1]


def duration_constants(duration_logpmf) -> DurationConstants:
    """:class:`DurationConstants` of a (K, max_duration) log-pmf."""
    return DurationConstants(read_only(duration_logpmf))


_PARAMS_CONSTANTS = weakref.WeakKeyDictionary()


def params_duration_constants(params) -> DurationConstants:
    """:func:`duration_constants` of an ``HSMMParams``, computed once per params object (its
    arrays are read-only), so that repeated scores and filters of one model reuse its
    hazards, their logs and the upper-bound pair."""
    dc = _PARAMS_CONSTANTS.get(params)
    if dc is None:
        dc = _PARAMS_CONSTANTS[params] = duration_constants(params.duration_logpmf)
    return dc


def log_likelihood_per_sequence(log_c: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """The sum of the log normalisers of each sequence."""
    return np.add.reduceat(log_c, starts) if log_c.size else np.zeros(0)


def needs_log_space(gap, starts, ends, log_z, cells_per_step) -> np.ndarray:
    """Boolean (n_sequences,): the sequences whose scaled pass may be off by more than
    ``EXACT_RTOL`` (``gap``: per sequence ``sum_t (max_k log b_t(k) - log C_t)``; see the
    module docstring for the bound)."""
    limit = math.log(EXACT_RTOL) - _LOG_DBL_MIN - np.log((ends - starts) * cells_per_step)
    with np.errstate(invalid="ignore"):
        return ~(gap - log_z <= limit)  # NaN (e.g. -inf - -inf) counts as risky


def _rows(starts, ends, seqs, n_rows) -> np.ndarray:
    mask = np.zeros(n_rows, dtype=bool)
    for s in seqs:
        mask[starts[s]:ends[s]] = True
    return mask


def safe_log(x) -> np.ndarray:
    """``log(x)``, C-contiguous, ``-inf`` for 0 without a warning."""
    with np.errstate(divide="ignore"):
        return np.ascontiguousarray(np.log(x))


def _lse_rows(x: np.ndarray) -> np.ndarray:
    m = x.max(axis=1)
    safe = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return safe + np.log(np.exp(x - safe[:, None]).sum(axis=1))



def read_only(a) -> np.ndarray:
    """``a`` as a read-only C-contiguous float64 array (a view where it already is one): the
    parameters a kernel gets then have one numba type whether they come from EM (writable
    arrays) or a fitted model (frozen), so each kernel compiles one signature, not two."""
    view = np.ascontiguousarray(a, dtype=np.float64).view()
    view.flags.writeable = False
    return view


class HSMMForward(NamedTuple):
    """The scaled HSMM forward pass of every sequence (rows of uncertified sequences
    replaced by the exact pass's in :func:`hsmm_forward`)."""

    probs: np.ndarray
    log_c: np.ndarray
    log_z: np.ndarray  # per sequence: 0 (censored) or log of the end mass at the last frame
    scaled_b: np.ndarray
    start: np.ndarray
    end: np.ndarray
    gap: np.ndarray  # per sequence: sum_t (max_k log b_t(k) - log C_t)
    risky: np.ndarray  # per sequence: the forward bound does not certify the scaled pass


def hsmm_scaled_forward(log_b, starts, ends, pi, A, dc, censor_final_segment) -> HSMMForward:
    """The scaled HSMM forward of every sequence and which ones its bound leaves
    uncertified (``risky``)."""
    probs, log_c, scaled_b, start, end, gap = _kernels.hsmm_forward(
        log_b, starts, ends, read_only(pi), read_only(A), dc.hazard, dc.continuation,
        dc.lo, dc.hi)
    if censor_final_segment:
        log_z = np.zeros(ends.size)
    else:
        with np.errstate(divide="ignore"):
            log_z = np.log(end[ends - 1].sum(axis=1))
    K, D = dc.logpmf.shape
    risky = needs_log_space(gap, starts, ends, log_z, K * (D + K + 3))
    return HSMMForward(probs, log_c, log_z, scaled_b, start, end, gap, risky)


def hsmm_log_forward(log_b, starts, ends, seqs, pi, A, dc, fwd, censor_final_segment):
    """The exact forward (``_kernels.hsmm_forward_log``) over ``seqs``, written into
    ``fwd``'s ``probs``, ``log_c`` and ``log_z``; returns its ``(lsb, ls, le)`` for the
    log-space backward."""
    lprobs, llog_c, lsb, ls, le, _ = _kernels.hsmm_forward_log(
        log_b, starts, ends, seqs, read_only(pi), read_only(A), dc.hazard, dc.continuation,
        dc.log_survival, dc.logpmf, dc.lo, dc.hi)
    for s in seqs:
        rows = slice(starts[s], ends[s])
        fwd.probs[rows] = lprobs[rows]
        fwd.log_c[rows] = llog_c[rows]
    if not censor_final_segment:
        fwd.log_z[seqs] = _lse_rows(le[ends[seqs] - 1])
    return lsb, ls, le


def upper_certifies(log_c, upper, starts, ends, seqs, final=None) -> np.ndarray:
    """Boolean (len(seqs),): whether the upper-bound pass ``upper`` (``(probs, log_c,
    ..., gap)`` of ``_kernels.*_forward_up``) certifies the scaled pass's ``log_c`` of
    each sequence of ``seqs``.

    The scaled pass only loses mass (underflow rounds products down), so each of its
    quantities bounds the exact one from below; the upper pass raises every product of
    nonzero factors that underflows to the smallest normal double, so (the recursion
    being monotone and homogeneous) each of its quantities times its normalisers bounds
    the exact one from above. When the two prefix likelihoods differ by at most
    ``EXACT_RTOL`` relative at every step, so do the scaled pass's prefix likelihoods, and
    its filtered probabilities are exact to ``2 EXACT_RTOL``. ``final``: the lower and
    upper end masses at each sequence's last frame (complete final segment), compared
    the same way."""
    up_probs, up_log_c, up_gap = upper[0], upper[1], upper[-1]
    ok = np.zeros(len(seqs), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, s in enumerate(seqs):
            if not np.isfinite(up_gap[s]):  # the upper pass stopped: not certified
                continue
            t0, t1 = starts[s], ends[s]
            scales = np.cumsum(up_log_c[t0:t1] - log_c[t0:t1])
            diff = scales + np.log(up_probs[t0:t1].sum(axis=1))
            good = bool(np.all(diff <= EXACT_RTOL))
            if good and final is not None:
                low, high = final[0][s], final[1][s]
                if low > 0.0:
                    good = scales[-1] + math.log(high) - math.log(low) <= EXACT_RTOL
                else:  # no end mass: exact only if none is possible
                    good = high == 0.0
            ok[i] = good
    return ok


def hsmm_forward(log_b, starts, ends, pi, A, dc, censor_final_segment) -> HSMMForward:
    """Scaled forward for every sequence, then, for those the forward bound does not
    certify, the upper-bound pass (:func:`upper_certifies`), and the exact forward
    for those neither certifies (their rows of ``probs``/``log_c`` and their ``log_z``
    replaced)."""
    fwd = hsmm_scaled_forward(log_b, starts, ends, pi, A, dc, censor_final_segment)
    redo = fwd.risky.copy()
    if redo.any():
        seqs = np.flatnonzero(redo)
        upper = _kernels.hsmm_forward_up(log_b, starts, ends, seqs, read_only(pi),
                                         read_only(A), *dc.upper_pair, dc.lo, dc.hi,
                                         fwd.log_c, EXACT_RTOL)
        final = None
        if not censor_final_segment:
            final = (fwd.end[ends - 1].sum(axis=1), upper[4][ends - 1].sum(axis=1))
        redo[seqs] = ~upper_certifies(fwd.log_c, upper, starts, ends, seqs, final)
    if redo.any():
        hsmm_log_forward(log_b, starts, ends, np.flatnonzero(redo), pi, A, dc, fwd,
                         censor_final_segment)
    return fwd


def hmm_forward(log_b, starts, ends, initial_probs, A, forward_only=False):
    """Scaled HMM forward, then log space for the sequences that need it:
    ``(probs, log_c, scaled_b, redo)``, with ``redo`` the log-space pass or None.
    ``forward_only`` (no backward pass follows) lets the upper-bound pass
    (:func:`upper_certifies`) certify the sequences the forward bound does not."""
    pi, A = read_only(initial_probs), read_only(A)
    probs, log_c, scaled_b, gap = _kernels.hmm_forward(log_b, starts, ends, pi, A)
    K = A.shape[0]
    redo = needs_log_space(gap, starts, ends, 0.0, K * (K + 2))
    if forward_only and redo.any():
        seqs = np.flatnonzero(redo)
        upper = _kernels.hmm_forward_up(log_b, starts, ends, seqs, pi, A, log_c, EXACT_RTOL)
        redo[seqs] = ~upper_certifies(log_c, upper, starts, ends, seqs)
    if not redo.any():
        return probs, log_c, scaled_b, None
    seqs = np.flatnonzero(redo)
    log_A = safe_log(A)
    lprobs, llog_c, la, lsb = _kernels.hmm_forward_log(log_b, starts, ends, seqs,
                                                       safe_log(initial_probs), log_A)
    rows = _rows(starts, ends, seqs, log_b.shape[0])
    probs[rows] = lprobs[rows]
    log_c[rows] = llog_c[rows]
    return probs, log_c, scaled_b, (redo, seqs, rows, la, lsb, log_A)


def hmm_forward_backward(log_b, starts, ends, initial_probs, transition_matrix):
    """``(gamma, transition counts, scaled backward messages, log_c)``, exact."""
    A = read_only(transition_matrix)
    alpha, log_c, scaled_b, redo = hmm_forward(log_b, starts, ends, initial_probs, A)
    fast = np.arange(starts.size) if redo is None else np.flatnonzero(~redo[0])
    gamma, trans, beta = _kernels.hmm_backward(alpha, scaled_b, starts, ends, fast, A)
    if redo is not None:
        _, seqs, rows, la, lsb, log_A = redo
        lgamma, ltrans, lbeta = _kernels.hmm_backward_log(la, lsb, starts, ends, seqs, log_A)
        gamma[rows] = lgamma[rows]
        with np.errstate(over="ignore"):
            beta[rows] = np.exp(lbeta[rows])
        trans = trans + ltrans
    return gamma, trans, beta, log_c


class HSMMBackward(NamedTuple):
    """Posteriors, backward messages and expected counts of :func:`hsmm_forward_backward`."""

    gamma: np.ndarray
    start_probs: np.ndarray
    bstart: np.ndarray
    duration_counts: np.ndarray
    censored_counts: np.ndarray
    transition_counts: np.ndarray
    first_starts: np.ndarray  # (n_sequences, K): start_probs at each sequence's first frame


#: above ``G - log Z`` of ``_SECOND_ORDER_LIMIT - 2 log(n T_s)`` nats the backward bound
#: is not tried: its second-order term (the backward's own underflow times the
#: forward's) is ``(n T_s 2.2e-308)^2 exp(G)``, and must stay below ``EXACT_RTOL``
_SECOND_ORDER_LIMIT = math.log(EXACT_RTOL) - 2.0 * _LOG_DBL_MIN


def hsmm_forward_backward(log_b, starts, ends, initial_probs, transition_matrix,
                          duration_logpmf, censor_final_segment=True, with_start_probs=True):
    """Compiled HSMM forward then backward, exact: ``(log-likelihood per sequence,
    HSMMBackward)``.

    A sequence the forward bound does not certify (long or badly fitted) gets a second
    chance from its backward pass: the largest scaled backward message ``B`` of any
    (state, elapsed) cell bounds the effect of every underflow by ``n * T_s * 2.2e-308 * B``
    (first order; the backward's own underflows only enter multiplied by the forward's).
    Only the sequences neither bound certifies run the exact kernels.
    ``with_start_probs=False`` (EM, which needs only ``first_starts``) leaves
    ``start_probs`` ``None``.
    """
    A = read_only(transition_matrix)
    dc = duration_constants(duration_logpmf)
    fwd = hsmm_scaled_forward(log_b, starts, ends, initial_probs, A, dc,
                              censor_final_segment)
    if censor_final_segment:
        log_final = dc.log_survival
    else:
        log_final = dc.logpmf
    final = np.ascontiguousarray(np.exp(log_final))
    if censor_final_segment:  # log_z = 0: no end mass to divide by
        scale = np.ones(ends.size)
    else:
        with np.errstate(over="ignore"):
            scale = np.where(np.isfinite(fwd.log_z), np.exp(-fwd.log_z), 0.0)
    pmf = np.ascontiguousarray(np.exp(dc.logpmf))
    K, D = dc.logpmf.shape
    cells = np.log((ends - starts) * K * (D + K + 3))
    fast = np.flatnonzero(fwd.gap - fwd.log_z <= _SECOND_ORDER_LIMIT - 2.0 * cells)
    gamma, bstart, dur, cens, trans, largest_bend = _kernels.hsmm_backward(
        fwd.scaled_b, fwd.start, fwd.end, starts, ends, fast, A, pmf, final, scale,
        dc.lo, dc.hi)
    redo = fwd.risky
    if redo.any():  # (EM: never, on the benchmark's data and NuiSI)
        redo = redo.copy()
        risky = np.flatnonzero(fwd.risky)
        for s in risky[np.isin(risky, fast)]:
            redo[s] = not backward_certifies(log_b, fwd.log_c, starts[s], ends[s],
                                             largest_bend[s], dc)
        if np.any(redo[fast]):  # rerun without them, so that their counts do not enter
            gamma, bstart, dur, cens, trans, _ = _kernels.hsmm_backward(
                fwd.scaled_b, fwd.start, fwd.end, starts, ends, np.flatnonzero(~redo), A,
                pmf, final, scale, dc.lo, dc.hi)
    start_probs = fwd.start * bstart if with_start_probs else None
    first_starts = fwd.start[starts] * bstart[starts]
    if redo.any():
        seqs = np.flatnonzero(redo)
        lsb, ls, le = hsmm_log_forward(log_b, starts, ends, seqs, initial_probs, A, dc, fwd,
                                       censor_final_segment)
        log_scale = np.where(np.isfinite(fwd.log_z), -fwd.log_z, -np.inf)
        lgamma, lstart, lbstart, ldur, lcens, ltrans = _kernels.hsmm_backward_log(
            lsb, ls, le, starts, ends, seqs, safe_log(A), dc.logpmf,
            read_only(log_final), log_scale, dc.lo, dc.hi)
        rows = _rows(starts, ends, seqs, log_b.shape[0])
        gamma[rows] = lgamma[rows]
        if with_start_probs:
            start_probs[rows] = lstart[rows]
        first_starts[seqs] = lstart[starts[seqs]]
        with np.errstate(over="ignore"):
            bstart[rows] = np.exp(lbstart[rows])
        dur, cens, trans = dur + ldur, cens + lcens, trans + ltrans
    log_likelihood = log_likelihood_per_sequence(fwd.log_c, starts) + fwd.log_z
    return log_likelihood, HSMMBackward(gamma, start_probs, bstart, dur, cens, trans,
                                        first_starts)


def backward_certifies(log_b, log_c, t0, t1, largest_bend, dc) -> bool:
    """Whether the backward bound certifies the scaled pass of the sequence ``t0:t1``.

    The scaled backward message of any (state k, elapsed) cell at t is at most
    ``max_e P_k(t..t+e) * max(bend)``, with ``P_k`` the product of k's scaled emissions
    over at most ``hi_k`` frames; ``log P`` is bounded by the largest sum of
    ``max(0, log b_u(k) - log C_u)`` over ``hi_k`` consecutive frames."""
    if not np.isfinite(largest_bend):
        return False
    K, D = dc.logpmf.shape
    gain = np.maximum(log_b[t0:t1] - log_c[t0:t1, None], 0.0)
    cs = np.vstack([np.zeros(K), np.cumsum(gain, axis=0)])
    n = t1 - t0
    log_p = max(float(np.max(cs[np.minimum(np.arange(n) + h, n), k] - cs[:n, k]))
                for k, h in enumerate(dc.hi))
    with np.errstate(divide="ignore"):
        log_bound = log_p + math.log(largest_bend) if largest_bend > 0 else -np.inf
    limit = math.log(EXACT_RTOL) - _LOG_DBL_MIN - math.log(n * K * (D + K + 3))
    return bool(log_bound <= limit)
