"""Duration models over d = 1 … max_duration, as log-pmfs of shape (K, max_duration).

Entry ``[k, d - 1]`` is ``log p_k(d)``. Each model builds an initial pmf from observed
segment lengths and re-estimates the pmf from expected duration counts (K, max_duration)
in the M-step of EM. :func:`survival`, :func:`hazard`, :func:`log_hazard`,
:func:`duration_support` and :func:`spread_censored` are the helpers that the inference and
EM code share; the first ones come from one compiled pass over each row's support,
remembered for the last pmf asked for (:func:`_tables`).

Negligible tails are cut: :class:`GaussianDurations` sets every entry whose pmf is below
:data:`NEGLIGIBLE_PMF` (1e-12) times its row's maximum to exactly zero (``-inf`` in log) and
renormalises (:func:`truncate_negligible`), except where the M-step's counts are not
negligible (:data:`NEGLIGIBLE_COUNT`, which bounds what a cut costs), so each state's pmf
has a support ``[lo_k, hi_k]`` that the inference kernels loop over instead of
1 … max_duration. The support is a property of the fitted pmf: it moves with every M-step.
The Gaussian maximum-likelihood M-step is compiled (:func:`_gaussian_mle_rows`).
"""

import logging
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from hsmm_study.models import DURATION_MODEL_NAMES

logger = logging.getLogger(__name__)


def _logsumexp(x: np.ndarray, axis=None, keepdims: bool = False) -> np.ndarray:
    """``log sum exp`` for finite-maximum inputs (scipy's has a large per-call overhead)."""
    m = np.max(x, axis=axis, keepdims=True)
    out = m + np.log(np.sum(np.exp(x - m), axis=axis, keepdims=True))
    return out if keepdims else np.squeeze(out, axis=axis)


class _Tables(NamedTuple):
    pmf: np.ndarray
    survival: np.ndarray
    log_survival: np.ndarray
    hazard: np.ndarray
    continuation: np.ndarray


@njit(cache=True)
def _logaddexp(x, y):
    """numpy's ``logaddexp`` (same branches, so the same rounding)."""
    if x == y:
        return x + np.log(2.0)
    tmp = x - y
    if tmp > 0:
        return x + np.log1p(np.exp(-tmp))
    if tmp <= 0:
        return y + np.log1p(np.exp(tmp))
    return tmp


#: a row with a finite log-pmf entry below this (or above its negative: not a pmf) takes
#: the log-space recurrence for its survival (linear tail sums would under- or overflow)
_LINEAR_FLOOR = -700.0


@njit(cache=True)
def _tables_kernel(logpmf):
    """The pmf, survival, log survival, hazard and continuation of a (K, D) log-pmf in one
    pass over each row's support (beyond ``hi`` the values of a dead state: S = 0, h = 1,
    r = 0). Survival as tail sums of the pmf, hazard and continuation as their ratios;
    a row with an entry below ``exp(_LINEAR_FLOOR)`` (or above its inverse) gets its log
    survival from the ``logaddexp`` recurrence and the ratios from their logs (exact where
    linear values underflow)."""
    K, D = logpmf.shape
    pmf = np.empty((K, D))
    surv = np.empty((K, D))
    log_s = np.empty((K, D))
    h = np.empty((K, D))
    r = np.empty((K, D))
    for k in range(K):
        for d in range(D):  # a dead state's values (overwritten on the support)
            pmf[k, d] = 0.0
            surv[k, d] = 0.0
            log_s[k, d] = -np.inf
            h[k, d] = 1.0
            r[k, d] = 0.0
        top = -1
        linear = True
        for d in range(D - 1, -1, -1):
            v = logpmf[k, d]
            if v > -np.inf:
                if top < 0:
                    top = d
                if v < _LINEAR_FLOOR or v > -_LINEAR_FLOOR:
                    linear = False
        if linear:
            acc = 0.0
            for d in range(top, -1, -1):
                p = np.exp(logpmf[k, d])
                pmf[k, d] = p
                acc += p
                surv[k, d] = acc
                log_s[k, d] = np.log(acc)
            for d in range(top + 1):
                h[k, d] = min(pmf[k, d] / surv[k, d], 1.0)
                if d < top:
                    r[k, d] = min(surv[k, d + 1] / surv[k, d], 1.0)
            continue
        acc = -np.inf
        for d in range(top, -1, -1):
            acc = _logaddexp(acc, logpmf[k, d])
            log_s[k, d] = acc
        for d in range(top + 1):
            pmf[k, d] = np.exp(logpmf[k, d])
            surv[k, d] = np.exp(log_s[k, d])
            h[k, d] = min(np.exp(logpmf[k, d] - log_s[k, d]), 1.0)
            if d < top:
                r[k, d] = min(np.exp(log_s[k, d + 1] - log_s[k, d]), 1.0)
    return pmf, surv, log_s, h, r


_TABLES_CACHE: list = [None]  # (the log-pmf, its _Tables): the last one asked for


def _tables(duration_logpmf) -> _Tables:
    """:func:`_tables_kernel` of a log-pmf, remembered for the last log-pmf (compared by
    value): one EM iteration asks for the tables of one pmf several times (the E-step's
    hazards and survival, the censored spreading and the M-step). Callers get the
    remembered arrays: they must not write to them (the public functions return copies)."""
    logpmf = np.asarray(duration_logpmf, dtype=float)
    cached = _TABLES_CACHE[0]
    if (cached is not None and cached[0].shape == logpmf.shape
            and np.array_equal(cached[0], logpmf)):
        return cached[1]
    key = np.array(logpmf, dtype=float, order="C")  # writable, contiguous: one signature
    if key.ndim != 2:
        raise ValueError(f"duration_logpmf must be 2-d (K, max_duration), found shape "
                         f"{key.shape}")
    tables = _Tables(*_tables_kernel(key))
    _TABLES_CACHE[0] = (key, tables)
    return tables


def log_survival(duration_logpmf: np.ndarray) -> np.ndarray:
    """``log S_k(d) = log sum_{d' >= d} p_k(d')`` (K, max_duration)."""
    return _tables(duration_logpmf).log_survival.copy()


def survival(duration_logpmf: np.ndarray) -> np.ndarray:
    """``S_k(d)``, the probability that a segment of state k lasts at least d steps."""
    return _tables(duration_logpmf).survival.copy()


def hazard(duration_logpmf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(h, r)`` with ``h_k(d) = p_k(d) / S_k(d)`` (end now, given d steps so far) and
    ``r_k(d) = S_k(d + 1) / S_k(d)`` (continue); both (K, max_duration), 1 and 0 where
    ``S_k(d) = 0``."""
    tables = _tables(duration_logpmf)
    return tables.hazard.copy(), tables.continuation.copy()


def log_hazard(duration_logpmf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(log h, log r)`` of :func:`hazard`, computed in log space (exact also where the
    linear values underflow); ``log h = 0`` and ``log r = -inf`` where ``S_k(d) = 0``."""
    logpmf = np.asarray(duration_logpmf, dtype=float)
    log_s = log_survival(logpmf)
    alive = np.isfinite(log_s)
    log_h = np.zeros_like(logpmf)
    log_h[alive] = np.minimum(logpmf[alive] - log_s[alive], 0.0)
    log_next = np.concatenate([log_s[:, 1:], np.full((logpmf.shape[0], 1), -np.inf)], axis=1)
    log_r = np.full_like(logpmf, -np.inf)
    log_r[alive] = np.minimum(log_next[alive] - log_s[alive], 0.0)
    return log_h, log_r


def duration_support(duration_logpmf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` (K,) int64: the shortest and longest duration with ``p_k(d) > 0``.

    Entries outside ``[lo_k, hi_k]`` are ``-inf``; entries inside may be ``-inf`` too.
    """
    finite = np.isfinite(np.asarray(duration_logpmf, dtype=float))
    if not np.all(finite.any(axis=1)):
        row = int(np.flatnonzero(~finite.any(axis=1))[0])
        raise ValueError(f"duration_logpmf row {row} is -inf for every duration")
    d = finite.shape[1]
    lo = finite.argmax(axis=1) + 1
    hi = d - finite[:, ::-1].argmax(axis=1)
    return lo.astype(np.int64), hi.astype(np.int64)


#: pmf entries below this fraction of their row's maximum are set to zero (GaussianDurations)
NEGLIGIBLE_PMF = 1e-12
_LOG_NEGLIGIBLE_PMF = float(np.log(NEGLIGIBLE_PMF))
#: a cut may drop durations whose expected M-step counts total at most this, per state
#: (what the cut can cost: see :func:`truncate_negligible`)
NEGLIGIBLE_COUNT = 1e-12


def _negligible_tails(candidate: np.ndarray, counts: np.ndarray, budget: float) -> np.ndarray:
    """The outer runs of ``candidate`` at each end of every row whose ``counts`` total at most
    ``budget / 2`` per end (suffixes and prefixes: a cut shrinks the support)."""
    half = 0.5 * budget
    right = (np.cumsum(~candidate[:, ::-1], axis=1) == 0) & (
        np.cumsum(counts[:, ::-1], axis=1) <= half)
    left = (np.cumsum(~candidate, axis=1) == 0) & (np.cumsum(counts, axis=1) <= half)
    return right[:, ::-1] | left


def truncate_negligible(duration_logpmf: np.ndarray, rtol: float = NEGLIGIBLE_PMF,
                        counts: np.ndarray | None = None,
                        count_budget: float | None = None) -> np.ndarray:
    """The log-pmf with every entry below ``rtol`` times its row's maximum set to ``-inf``,
    renormalised (each row keeps at least its maximum).

    With ``counts`` (the expected duration counts of the M-step, same shape) such an entry
    is cut only where its count is zero, or where it lies in a tail of the row (every
    entry from it to the row's end a candidate) whose counts total at most
    ``count_budget / 2`` (default :data:`NEGLIGIBLE_COUNT`), so each row's cut counts total
    at most ``count_budget``. What that costs: with ``c`` the total cut count over all
    rows, the parameters whose posterior gave the counts lose at most ``-log(1 - c)``
    (about ``c``) nats of log-likelihood by the cut (the posterior probability of the
    paths with a cut duration is at most their expected number of such segments, and
    renormalising only raises the others). ``count_budget=0`` never cuts an entry with a
    positive count (EM's supports then never shrink: an E-step gives positive, if
    astronomically small, counts everywhere in the previous support)."""
    logpmf = np.array(duration_logpmf, dtype=float)
    peak = logpmf.max(axis=1, keepdims=True)
    cut = logpmf < peak + np.log(rtol)
    if counts is not None:
        counts = np.asarray(counts, dtype=float)
        budget = NEGLIGIBLE_COUNT if count_budget is None else float(count_budget)
        cut &= ~(counts > 0) | _negligible_tails(cut, counts, budget)
    logpmf[cut] = -np.inf
    return logpmf - _logsumexp(logpmf, axis=1, keepdims=True)


def spread_censored(
    censored_counts: np.ndarray, duration_logpmf: np.ndarray
) -> np.ndarray:
    """Expected full-duration counts of right-censored segments.

    ``censored_counts[k, d - 1]`` is the expected number of segments of state k seen for d
    steps at the end of a sequence (still running); their full duration d' >= d is spread
    in proportion to ``p_k(d')``: ``p_k(d') * sum_{d <= d'} c_k(d) / S_k(d)``.
    """
    tables = _tables(duration_logpmf)
    counts = np.ascontiguousarray(censored_counts, dtype=float)
    if counts.shape != tables.pmf.shape:
        raise ValueError(f"censored_counts must have shape {tables.pmf.shape}, found "
                         f"{counts.shape}")
    return _spread_kernel(counts, tables.pmf, tables.survival)


@njit(cache=True)
def _spread_kernel(counts, pmf, survival):
    """``pmf * cumsum(counts / survival)`` along each row (0 where the survival is 0)."""
    K, D = counts.shape
    out = np.empty((K, D))
    for k in range(K):
        acc = 0.0
        for d in range(D):
            s = survival[k, d]
            acc += counts[k, d] / s if s > 0 else 0.0
            out[k, d] = pmf[k, d] * acc
    return out


def gaussian_logpmf(mean: np.ndarray, std: np.ndarray, max_duration: int) -> np.ndarray:
    """Discretised normal per state, renormalised over d = 1 … max_duration: (K, max_duration)."""
    mean = np.atleast_1d(np.asarray(mean, dtype=float))
    std = np.atleast_1d(np.asarray(std, dtype=float))
    if np.any(~np.isfinite(std)) or np.any(std <= 0):
        raise ValueError(f"duration std must be positive and finite, found {std.tolist()}")
    d = np.arange(1, max_duration + 1, dtype=float)
    logits = -0.5 * ((d[None, :] - mean[:, None]) / std[:, None]) ** 2
    return logits - _logsumexp(logits, axis=1, keepdims=True)


def _check_counts(counts: np.ndarray, previous_logpmf: np.ndarray) -> np.ndarray:
    counts = np.ascontiguousarray(counts, dtype=float)
    if counts.shape != np.shape(previous_logpmf):
        raise ValueError(
            f"duration counts must have shape {np.shape(previous_logpmf)}, found {counts.shape}"
        )
    if counts.ndim != 2:
        raise ValueError(f"duration counts must be 2-d (K, max_duration), found shape "
                         f"{counts.shape}")
    clipped, ok = _clipped_counts(counts)
    if not ok:
        raise ValueError("duration counts must be finite and non-negative")
    return clipped


@njit(cache=True)
def _clipped_counts(counts):
    """``(max(counts, 0), ok)``: ``ok`` is False if an entry is not finite or below
    ``-1e-9`` (one pass instead of numpy's several)."""
    K, D = counts.shape
    out = np.empty((K, D))
    ok = True
    for k in range(K):
        for d in range(D):
            v = counts[k, d]
            if not (np.isfinite(v) and v >= -1e-9):
                ok = False
            out[k, d] = v if v >= 0.0 else 0.0
    return out, ok


def _start_m_step(counts, previous_logpmf):
    """Validated counts, their per-state totals, a copy of the previous pmf to update, and
    the mask of states with counts (the others keep their pmf, logged)."""
    counts = _check_counts(counts, previous_logpmf)
    total = counts.sum(axis=1)
    has = total > 1e-10
    if np.any(~has):
        logger.info("duration states %s got no counts; keeping their pmf",
                    np.flatnonzero(~has).tolist())
    return counts, total, np.array(previous_logpmf, dtype=float), has


def _expected_log_likelihood(counts: np.ndarray, logpmf: np.ndarray) -> np.ndarray:
    """``sum_d c_d log p(d)`` per row (entries without counts contribute 0, even at -inf)."""
    with np.errstate(invalid="ignore"):
        return np.where(counts > 0, counts * logpmf, 0.0).sum(axis=-1)


#: terms of the normaliser more than this below its largest are skipped (each below 2e-22
#: of the sum: a row of 10^4 of them moves it by less than 2e-18, within its rounding)
_EXP_ZERO = -50.0


@njit(inline="always")
def _window(a, b, f0, f1):
    """``(first, stop, m)``: the range of durations whose ``a u + b u^2`` is within
    ``-_EXP_ZERO`` of the largest ``m`` over the grid (``b < 0``: the values fall away from
    the vertex, so the others are negligible terms of the normaliser)."""
    D = f0.shape[0]
    step = f0[1] - f0[0] if D > 1 else 1.0
    vertex = (-a / (2.0 * b) - f0[0]) / step  # in index units
    width = np.sqrt((-a * a / (4.0 * b) + 1.0 - _EXP_ZERO) / -b) / step
    if b < 0.0 and np.isfinite(vertex) and np.isfinite(width):
        near = int(min(max(np.floor(vertex), 0.0), D - 1.0))
        m = -np.inf
        for d in range(max(near - 1, 0), min(near + 3, D)):
            v = a * f0[d] + b * f1[d]
            if v > m:
                m = v
        # the values within -_EXP_ZERO of m lie within `width` of the vertex
        width = np.sqrt((-a * a / (4.0 * b) - m - _EXP_ZERO) / -b) / step
        first = int(min(max(np.floor(vertex - width) - 1.0, 0.0), D))
        stop = int(min(max(np.ceil(vertex + width) + 2.0, 0.0), D))
        if np.isfinite(m) and np.isfinite(width) and first < stop:
            return first, stop, m
    m = -np.inf  # not a proper quadratic: every term
    for d in range(D):
        v = a * f0[d] + b * f1[d]
        if v > m:
            m = v
    return 0, D, m


@njit(cache=True)
def _row_objective(n, t0, t1, a, b, f0, f1, moments):
    """``n * (t . eta - log sum_d exp(eta . f(d)))`` and the log normaliser; ``moments``
    (5,) gets the family's ``E[u], E[u^2], E[u^2], E[u^3], E[u^4]`` at ``(a, b)`` (the
    Newton step's mean and covariance of the sufficient statistics) from the same terms."""
    first, stop, m = _window(a, b, f0, f1)
    acc = 0.0
    s0 = 0.0
    s1 = 0.0
    s01 = 0.0
    s11 = 0.0
    for d in range(first, stop):
        e = np.exp(a * f0[d] + b * f1[d] - m)
        acc += e
        s0 += e * f0[d]
        s1 += e * f1[d]
        s01 += e * f0[d] * f1[d]
        s11 += e * f1[d] * f1[d]
    lse = m + np.log(acc)
    moments[0] = s0 / acc
    moments[1] = s1 / acc
    moments[2] = s1 / acc  # E[u u] = E[u^2]
    moments[3] = s01 / acc
    moments[4] = s11 / acc
    return n * (t0 * a + t1 * b - lse), lse


@njit(inline="always")
def _newton_row(n, t0, t1, a, b, b_lo, b_hi, f0, f1, max_iter):
    """Maximise ``sum_d c_d log p(d)`` over the discretised, truncated normal family for one
    row (``n`` its total count, ``t0, t1`` its mean statistics); the final ``(a, b, lse)``.

    The family is exponential in ``(u, u^2)`` with ``u = (d - centre) / scale``, so the
    objective is concave in its natural parameters ``(a, b)``; projected Newton steps with
    backtracking never decrease it. ``min_std <= std <= 100 * max_duration`` is the box
    ``b_lo <= b <= b_hi`` with ``b = -scale^2 / (2 std^2)``. Stops when the Newton
    decrement is below 1e-15 relative, or the step no longer improves the objective or is
    below 1e-10."""
    moments = np.empty(5)
    trial_moments = np.empty(5)
    value, lse = _row_objective(n, t0, t1, a, b, f0, f1, moments)
    for _ in range(max_iter):
        m0, m1 = moments[0], moments[1]
        c00 = moments[2] - m0 * m0 + 1e-12
        c01 = moments[3] - m0 * m1
        c11 = moments[4] - m1 * m1 + 1e-12
        g0 = t0 - m0
        g1 = t1 - m1
        det = c00 * c11 - c01 * c01
        if not det > 0.0:
            break
        step0 = (c11 * g0 - c01 * g1) / det
        step1 = (c00 * g1 - c01 * g0) / det
        if not (np.isfinite(step0) and np.isfinite(step1)):
            break
        if (b <= b_lo * (1 - 1e-12) and step1 < 0) or (b >= b_hi * (1 + 1e-12)
                                                      and step1 > 0):
            step0 = g0 / max(c00, 1e-300)
            step1 = 0.0
        # Newton decrement: the objective can gain about n * grad.step / 2 at most
        if not n * (g0 * step0 + g1 * step1) > 1e-15 * max(abs(value), 1.0):
            break
        improved = False
        for _ in range(30):
            trial_a = a + step0
            trial_b = min(max(b + step1, b_lo), b_hi)
            trial_value, trial_lse = _row_objective(n, t0, t1, trial_a, trial_b, f0, f1,
                                                    trial_moments)
            if trial_value >= value:
                improved = trial_value > value
                a, b, value, lse = trial_a, trial_b, trial_value, trial_lse
                for i in range(5):
                    moments[i] = trial_moments[i]
                break
            step0 *= 0.5
            step1 *= 0.5
        if not (improved and max(abs(step0), abs(step1)) >= 1e-10):
            break
    return a, b, lse


@njit(inline="always")
def _row_ell(counts_k, logpmf_k):
    """``sum_d c_d log p(d)`` over the entries with counts (:func:`_expected_log_likelihood`)."""
    total = 0.0
    for d in range(counts_k.shape[0]):
        if counts_k[d] > 0:
            total += counts_k[d] * logpmf_k[d]
    return total


@njit(inline="always")
def _cut_row(fitted, counts_k, log_rtol, half_budget, out_k):
    """:func:`truncate_negligible` of one row with counts, into ``out_k``."""
    D = fitted.shape[0]
    peak = -np.inf
    for d in range(D):
        if fitted[d] > peak:
            peak = fitted[d]
    limit = peak + log_rtol
    cut = np.empty(D)  # 1.0: cut
    for d in range(D):
        cut[d] = 1.0 if fitted[d] < limit and not counts_k[d] > 0 else 0.0
    acc = 0.0
    for d in range(D - 1, -1, -1):  # the tail from the right …
        acc += counts_k[d]
        if not (fitted[d] < limit and acc <= half_budget):
            break
        cut[d] = 1.0
    acc = 0.0
    for d in range(D):  # … and from the left
        acc += counts_k[d]
        if not (fitted[d] < limit and acc <= half_budget):
            break
        cut[d] = 1.0
    total = 0.0
    for d in range(D):
        if cut[d] == 0.0:
            total += np.exp(fitted[d] - peak)
    lse = peak + np.log(total)
    for d in range(D):
        out_k[d] = -np.inf if cut[d] != 0.0 else fitted[d] - lse


@njit(cache=True)
def _gaussian_mle_rows(counts, previous, min_std, max_iter, log_rtol, budget, never_worse):
    """The ``mle`` M-step of :class:`GaussianDurations` for rows with counts: per row the
    moment estimate and the previous pmf's moments, the Newton fit from the one whose pmf
    explains the counts better, kept where it is at least as good as the previous pmf
    (``never_worse``), cut by :func:`truncate_negligible`'s rule. One compiled pass per
    row: the moment pmf's normaliser and the Newton sums skip terms below ``_EXP_ZERO``."""
    K, D = counts.shape
    # the features u = (d - centre) / scale and u^2 for d = 1 … D, and the box (b_lo, b_hi)
    # of the std range (b = -scale^2 / (2 std^2)); in this body, not in functions of their
    # own (each compiled function costs a tenth of a second or more)
    centre = 0.5 * (D + 1)
    scale = max(float(D), 1.0)
    f0 = np.empty(D)
    f1 = np.empty(D)
    for d in range(D):
        f0[d] = (d + 1 - centre) / scale
        f1[d] = f0[d] * f0[d]
    b_lo = -(scale ** 2) / (2.0 * min_std ** 2)
    b_hi = -(scale ** 2) / (2.0 * (100.0 * D) ** 2)
    out = np.empty((K, D))
    for k in range(K):
        for d in range(D):
            out[k, d] = previous[k, d]
    fitted = np.empty(D)
    pmf = np.empty(D)
    for k in range(K):
        c = counts[k]
        n = 0.0
        for d in range(D):
            n += c[d]
        mean = 0.0
        for d in range(D):
            mean += c[d] / n * (d + 1)
        var = 0.0
        for d in range(D):
            var += c[d] / n * (d + 1 - mean) ** 2
        std = max(np.sqrt(var), min_std)
        prev_mean = 0.0
        for d in range(D):
            p = np.exp(previous[k, d])
            pmf[d] = p
            prev_mean += p * (d + 1)
        prev_var = 0.0
        for d in range(D):
            prev_var += pmf[d] * (d + 1 - prev_mean) ** 2
        prev_std = max(np.sqrt(prev_var), min_std)
        # the moment estimate's log-pmf (gaussian_logpmf): logits minus their normaliser
        for d in range(D):
            fitted[d] = -0.5 * ((d + 1 - mean) / std) ** 2
        m = -np.inf
        for d in range(D):
            m = max(m, fitted[d])
        acc = 0.0
        for d in range(D):
            if fitted[d] - m >= _EXP_ZERO:
                acc += np.exp(fitted[d] - m)
        lse = m + np.log(acc)
        ell_moment = 0.0
        for d in range(D):
            if c[d] > 0:
                ell_moment += c[d] * (fitted[d] - lse)
        ell_previous = _row_ell(c, previous[k])
        # the natural parameters (a, b) of the better start, b projected into the box
        start_mean, start_std = (prev_mean, prev_std) if ell_previous > ell_moment else (
            mean, std)
        b0 = -(scale ** 2) / (2.0 * start_std ** 2)
        a = -2.0 * b0 * (start_mean - centre) / scale
        b = min(max(b0, b_lo), b_hi)
        t0 = 0.0  # the mean statistics of the counts
        t1 = 0.0
        for d in range(D):
            t0 += c[d] * f0[d]
            t1 += c[d] * f1[d]
        t0 /= n
        t1 /= n
        a, b, lse = _newton_row(n, t0, t1, a, b, b_lo, b_hi, f0, f1, max_iter)
        for d in range(D):
            fitted[d] = a * f0[d] + b * f1[d] - lse
        if never_worse and not _row_ell(c, fitted) >= ell_previous:
            continue
        _cut_row(fitted, c, log_rtol, 0.5 * budget, out[k])
    return out


@dataclass(frozen=True)
class GaussianDurations:
    """Discretised normal durations (the reference setting); std floored at ``min_std``.

    The pmfs it returns have their negligible tails cut (:func:`truncate_negligible`:
    entries below ``1e-12`` of the row maximum are exactly zero, about mean ± 7.4 std), so
    the support moves with every M-step. The fit itself is over the untruncated family.

    ``method="mle"`` maximises the expected duration log-likelihood over the discretised,
    renormalised normal (starting from the better of the moment estimate and the previous
    pmf, so EM never loses likelihood in this step); ``method="moments"`` sets mean and std
    to the weighted moments of the counts (the usual shortcut, which ignores the
    discretisation and the truncation at max_duration and so is not an exact M-step).
    """

    min_std: float = 1.0
    method: str = "mle"

    def __post_init__(self):
        if not np.isfinite(self.min_std) or self.min_std <= 0:
            raise ValueError(f"min_std must be positive, found {self.min_std}")
        if self.method not in ("mle", "moments"):
            raise ValueError(f"method must be 'mle' or 'moments', found {self.method!r}")

    def from_lengths(self, lengths: list[np.ndarray], max_duration: int) -> np.ndarray:
        """Initial log-pmf from observed segment lengths per state (list of K arrays)."""
        mean = np.array([np.mean(x) for x in lengths], dtype=float)
        std = np.array([np.std(x) for x in lengths], dtype=float)
        # equal bins give a near-zero spread: start broad, EM narrows it
        std = np.maximum(std, np.maximum(self.min_std, 0.25 * mean))
        return truncate_negligible(gaussian_logpmf(mean, std, max_duration))

    def m_step(self, counts: np.ndarray, previous_logpmf: np.ndarray,
               never_worse: bool = True) -> np.ndarray:
        """New log-pmf from expected counts; a state without counts keeps its pmf.
        ``never_worse=False`` takes the fit even where the previous pmf (which need not be
        of the family, e.g. a shorter one padded with ``-inf``) explains the counts
        better."""
        counts, total, out, has = _start_m_step(counts, previous_logpmf)
        if not np.any(has):
            return out
        c = counts[has]
        if self.method == "moments":
            max_duration = counts.shape[1]
            d = np.arange(1, max_duration + 1, dtype=float)
            w = c / total[has, None]
            mean = w @ d
            std = np.maximum(np.sqrt((w * (d - mean[:, None]) ** 2).sum(axis=1)),
                             self.min_std)
            out[has] = truncate_negligible(gaussian_logpmf(mean, std, max_duration),
                                           counts=c)
            return out
        args = (float(self.min_std), 50, _LOG_NEGLIGIBLE_PMF, float(NEGLIGIBLE_COUNT),
                bool(never_worse))
        if has.all():  # no row to keep: the kernel starts from a copy of the previous pmf
            return _gaussian_mle_rows(counts, np.ascontiguousarray(out), *args)
        out[has] = _gaussian_mle_rows(np.ascontiguousarray(c),
                                      np.ascontiguousarray(out[has]), *args)
        return out


@dataclass(frozen=True)
class NonparametricDurations:
    """A free pmf per state; ``floor`` mixes in that much of the uniform pmf (0: exact EM).

    Not truncated: with ``floor > 0`` every entry is at least ``floor / max_duration``, so
    nothing is negligible by the 1e-12 rule unless ``floor`` is below about
    ``1e-12 * max_duration``; with ``floor = 0`` EM already gives exact zeros where there are
    no counts, and cutting small positive entries too would fix them at zero for every
    later iteration (EM cannot revive a zero), which a free pmf should not do silently.
    """

    floor: float = 1e-3

    def __post_init__(self):
        if not 0.0 <= self.floor < 1.0:
            raise ValueError(f"floor must be in [0, 1), found {self.floor}")

    def _normalise(self, probs: np.ndarray) -> np.ndarray:
        probs = probs / probs.sum(axis=1, keepdims=True)
        probs = (1.0 - self.floor) * probs + self.floor / probs.shape[1]
        with np.errstate(divide="ignore"):
            return np.log(probs)

    def from_lengths(self, lengths: list[np.ndarray], max_duration: int) -> np.ndarray:
        """Initial log-pmf: the Gaussian initialisation, floored."""
        return self._normalise(np.exp(GaussianDurations().from_lengths(lengths, max_duration)))

    def m_step(self, counts: np.ndarray, previous_logpmf: np.ndarray,
               never_worse: bool = True) -> np.ndarray:
        """Normalised expected counts; a state without counts keeps its pmf
        (``never_worse`` is accepted for the interface: this is the closed-form M-step)."""
        counts, _, out, has = _start_m_step(counts, previous_logpmf)
        if np.any(has):
            out[has] = self._normalise(counts[has])
        return out


#: ``duration_model`` name -> class (the names: :data:`hsmm_study.models.DURATION_MODEL_NAMES`).
DURATION_MODELS = dict(zip(DURATION_MODEL_NAMES, (GaussianDurations, NonparametricDurations),
                           strict=True))


def make_duration_model(name: str):
    """The duration model called ``name`` ("gaussian" or "nonparametric")."""
    if name not in DURATION_MODELS:
        raise ValueError(
            f"duration_model must be one of {sorted(DURATION_MODELS)}, found {name!r}"
        )
    return DURATION_MODELS[name]()
