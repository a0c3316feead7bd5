"""Compiled (numba) time recursions for the HMM and the explicit-duration HSMM.

All kernels take the concatenated log-emissions (T, K) and the sequence bounds
``starts``/``ends``; they are scaled recursions with per-step normaliser
``log C_t = log sum_k pred_t(k) b_t(k)``: the fast path shifts by the row maximum, and
when that underflows (an observation far from every predicted state) it is recomputed in
log space, so the result stays finite. ``scaled_b[t, k] = exp(log_b[t, k] - log C_t)`` is
shared by the forward and backward passes. The pure-numpy references are in
``_reference.py``.
"""

import numpy as np
from numba import njit

_MAX_EXP = 700.0
_FAST_MIN = 1e-250
# reassociation lets numba vectorise the (state, duration) reductions; no inf/NaN flags
_FLAGS = {"nsz", "arcp", "contract", "reassoc"}


@njit(cache=True)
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


@njit(cache=True)
def _emit(pred_mass, log_b_row, out_row):
    """Write ``exp(log_b - log C)`` into ``out_row`` and return ``log C``."""
    n = pred_mass.shape[0]
    m = log_b_row[0]
    for k in range(1, n):
        if log_b_row[k] > m:
            m = log_b_row[k]
    c = 0.0
    for k in range(n):
        e = np.exp(log_b_row[k] - m)
        out_row[k] = e
        c += pred_mass[k] * e
    if c > _FAST_MIN:
        inv = 1.0 / c
        for k in range(n):
            out_row[k] *= inv
        return m + np.log(c)
    log_c = _normaliser_log(pred_mass, log_b_row)
    for k in range(n):
        e = log_b_row[k] - log_c
        if e > _MAX_EXP:
            e = _MAX_EXP
        out_row[k] = np.exp(e)
    return log_c


@njit(cache=True)
def hmm_forward(log_b, starts, ends, pi, A):
    """Scaled forward: filtered probs (T, K), log C (T,), scaled emissions (T, K)."""
    T, K = log_b.shape
    probs = np.zeros((T, K))
    log_c = np.empty(T)
    scaled_b = np.empty((T, K))
    pred = np.empty(K)
    for s in range(starts.shape[0]):
        for t in range(starts[s], ends[s]):
            if t == starts[s]:
                for k in range(K):
                    pred[k] = pi[k]
            else:
                for k in range(K):
                    pred[k] = 0.0
                for i in range(K):
                    a = probs[t - 1, i]
                    if a != 0.0:
                        for k in range(K):
                            pred[k] += a * A[i, k]
            log_c[t] = _emit(pred, log_b[t], scaled_b[t])
            for k in range(K):
                probs[t, k] = pred[k] * scaled_b[t, k]
    return probs, log_c, scaled_b


@njit(cache=True)
def hmm_backward(alpha, scaled_b, starts, ends, A):
    """Scaled backward: posteriors (T, K), transition counts (K, K), messages (T, K)."""
    T, K = alpha.shape
    gamma = np.empty((T, K))
    beta = np.empty((T, K))
    trans = np.zeros((K, K))
    nxt = np.empty(K)
    for s in range(starts.shape[0]):
        t1 = ends[s] - 1
        for k in range(K):
            beta[t1, k] = 1.0
            gamma[t1, k] = alpha[t1, k]
        for t in range(t1 - 1, starts[s] - 1, -1):
            for j in range(K):
                nxt[j] = scaled_b[t + 1, j] * beta[t + 1, j]
            for i in range(K):
                acc = 0.0
                a = alpha[t, i]
                for j in range(K):
                    v = A[i, j] * nxt[j]
                    acc += v
                    trans[i, j] += a * v
                beta[t, i] = acc
                gamma[t, i] = a * acc
    return gamma, trans, beta


@njit(cache=True, fastmath=_FLAGS)
def hsmm_forward(log_b, starts, ends, pi, A, hazard, ratio):
    """Scaled explicit-duration forward over (state, elapsed duration).

    Returns filtered state probs (T, K), log C (T,), scaled emissions (T, K), segment
    start mass (T, K) and segment end mass (T, K), all scaled by the forward normalisers.
    The (K, D) predicted variable ``q[k, d]`` (before step t's emission) is updated in one
    pass per step; the previous step's emission is folded into the shift.
    """
    T, K = log_b.shape
    D = hazard.shape[1]
    probs = np.empty((T, K))
    log_c = np.empty(T)
    scaled_b = np.empty((T, K))
    start = np.empty((T, K))
    end = np.empty((T, K))
    q = np.zeros((K, D))
    q_new = np.zeros((K, D))
    pred_mass = np.empty(K)
    hend = np.empty(K)
    for s in range(starts.shape[0]):
        for t in range(starts[s], ends[s]):
            if t == starts[s]:
                for k in range(K):
                    start[t, k] = pi[k]
                    q_new[k, 0] = pi[k]
                    for d in range(1, D):
                        q_new[k, d] = 0.0
            else:
                for k in range(K):
                    start[t, k] = 0.0
                for j in range(K):
                    e = end[t - 1, j]
                    if e != 0.0:
                        for k in range(K):
                            start[t, k] += e * A[j, k]
                for k in range(K):
                    c = scaled_b[t - 1, k]
                    q_old_k = q[k]
                    q_new_k = q_new[k]
                    ratio_k = ratio[k]
                    q_new_k[0] = start[t, k]
                    for d in range(1, D):
                        q_new_k[d] = q_old_k[d - 1] * ratio_k[d - 1] * c
            for k in range(K):
                mass = 0.0
                hm = 0.0
                q_new_k = q_new[k]
                hazard_k = hazard[k]
                for d in range(D):
                    v = q_new_k[d]
                    mass += v
                    hm += v * hazard_k[d]
                pred_mass[k] = mass
                hend[k] = hm
            log_c[t] = _emit(pred_mass, log_b[t], scaled_b[t])
            for k in range(K):
                b = scaled_b[t, k]
                end[t, k] = hend[k] * b
                probs[t, k] = pred_mass[k] * b
            q, q_new = q_new, q
    return probs, log_c, scaled_b, start, end


@njit(cache=True, fastmath=_FLAGS)
def hsmm_backward(scaled_b, start, end, starts, ends, A, pmf, final, final_scale):
    """Scaled explicit-duration backward with segment posteriors.

    ``P[k, d]`` is the scaled emission product of a segment of k over t … t+d, shifted
    by one step per t. A sequence's final segment of observed length d weighs
    ``final[k, d-1] * final_scale[s]``: the survival with scale 1 (right-censored), or the
    pmf over the forward probability that a segment ends at the last frame (complete).
    Returns state posteriors (T, K), segment-start backward messages (T, K), expected
    counts of non-final segments (K, D), of final segments by observed length (K, D), and
    of transitions (K, K).
    """
    T, K = scaled_b.shape
    D = pmf.shape[1]
    bend = np.zeros((K, T + D))  # bend[k, t]: backward message after a segment ends at t
    bstart = np.empty((T, K))
    gamma = np.empty((T, K))
    dur = np.zeros((K, D))
    cens = np.zeros((K, D))
    trans = np.zeros((K, K))
    P = np.zeros((K, D))
    P_new = np.zeros((K, D))
    for s in range(starts.shape[0]):
        t0 = starts[s]
        t1 = ends[s]
        for k in range(K):
            for d in range(D):
                P[k, d] = 0.0
        for t in range(t1 - 1, t0 - 1, -1):
            for k in range(K):
                if t == t1 - 1:
                    bend[k, t] = 0.0  # the final segment is censored (handled below)
                else:
                    acc = 0.0
                    for j in range(K):
                        acc += A[k, j] * bstart[t + 1, j]
                    bend[k, t] = acc
            n_fin = t1 - t  # duration of a segment from t to the sequence end
            for k in range(K):
                b = scaled_b[t, k]
                # 1-d views let LLVM vectorise the duration loops
                p_old = P[k]
                p_new = P_new[k]
                pmf_k = pmf[k]
                bend_k = bend[k, t : t + D]
                dur_k = dur[k]
                p_new[0] = b
                for d in range(1, D):
                    p_new[d] = p_old[d - 1] * b
                st = start[t, k]
                acc = 0.0
                for d in range(D):
                    v = p_new[d] * pmf_k[d] * bend_k[d]
                    acc += v
                    dur_k[d] += st * v
                if n_fin <= D:
                    v = p_new[n_fin - 1] * final[k, n_fin - 1] * final_scale[s]
                    acc += v
                    cens[k, n_fin - 1] += st * v
                bstart[t, k] = acc
            P, P_new = P_new, P
        # transitions and state posteriors: gamma_t = sum_{t'<=t} starts - sum_{t'<t} ends
        for t in range(t0 + 1, t1):
            for j in range(K):
                e = end[t - 1, j]
                if e != 0.0:
                    for k in range(K):
                        trans[j, k] += e * A[j, k] * bstart[t, k]
        for k in range(K):
            g = 0.0
            for t in range(t0, t1):
                g += start[t, k] * bstart[t, k]
                if t > t0:
                    g -= end[t - 1, k] * bend[k, t - 1]
                gamma[t, k] = g if g > 0.0 else 0.0
    return gamma, bstart, dur, cens, trans


@njit(cache=True)
def hsmm_filter_step(probs, first, log_b_row, pi, A, hazard, ratio):
    """One HSMM filter step over (state, elapsed): new probs (K, D), state probs (K,),
    log-likelihood increment."""
    K, D = probs.shape
    pred = np.zeros((K, D))
    if first:
        for k in range(K):
            pred[k, 0] = pi[k]
    else:
        for j in range(K):
            e = 0.0
            for d in range(D):
                e += probs[j, d] * hazard[j, d]
            for k in range(K):
                pred[k, 0] += e * A[j, k]
        for k in range(K):
            for d in range(1, D):
                pred[k, d] = probs[k, d - 1] * ratio[k, d - 1]
    pred_mass = np.zeros(K)
    for k in range(K):
        for d in range(D):
            pred_mass[k] += pred[k, d]
    b = np.empty(K)
    log_c = _emit(pred_mass, log_b_row, b)
    state_probs = np.empty(K)
    for k in range(K):
        state_probs[k] = pred_mass[k] * b[k]
        for d in range(D):
            pred[k, d] *= b[k]
    return pred, state_probs, log_c


@njit(cache=True)
def hmm_filter_step(probs, first, log_b_row, pi, A):
    """One HMM filter step: new probs (K,), state probs (K,), log-likelihood increment."""
    K = probs.shape[0]
    pred = np.zeros(K)
    if first:
        for k in range(K):
            pred[k] = pi[k]
    else:
        for j in range(K):
            for k in range(K):
                pred[k] += probs[j] * A[j, k]
    b = np.empty(K)
    log_c = _emit(pred, log_b_row, b)
    for k in range(K):
        pred[k] *= b[k]
    return pred, pred.copy(), log_c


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
                best = -np.inf
                arg = 0
                for i in range(K):
                    v = delta[t - 1, i] + log_A[i, k]
                    if v > best:
                        best = v
                        arg = i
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
def hsmm_viterbi(log_b, starts, ends, log_pi, log_A, logpmf, logsurv):
    """Most probable segmentation (state path (T,)) with a right-censored final segment."""
    T, K = log_b.shape
    D = logpmf.shape[1]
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
                    best = -np.inf
                    arg = 0
                    for j in range(K):
                        v = vend[t - 1, j] + log_A[j, k]
                        if v > best:
                            best = v
                            arg = j
                    vstart[t, k] = best
                    arg_prev[t, k] = arg
            for k in range(K):
                best = -np.inf
                arg = 1
                emit = 0.0
                dmax = min(D, t - t0 + 1)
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


@njit(cache=True, fastmath=_FLAGS)
def gaussian_log_density(X, means, chol):
    """Log-density (T, K) of each row of X under N(means[k], chol[k] chol[k]^T), by forward
    substitution with the lower Cholesky factors; the innermost loop runs over time so
    that it vectorises."""
    T, D = X.shape
    K = means.shape[0]
    out = np.empty((T, K))
    XT = np.ascontiguousarray(X.T)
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
