"""Path-enumeration oracles: every state path (HMM) or segmentation (HSMM) of a short
sequence, in log space; slow (K**T paths) and independent of the recursions they check."""

import itertools

import numpy as np
from scipy.special import logsumexp

from hsmm_study.models.durations import log_survival


def _log(x):
    with np.errstate(divide="ignore"):
        return np.log(x)


def runs_of(path):
    """Runs ``(state, length)`` of a state path."""
    return [(k, len(list(g))) for k, g in itertools.groupby(path)]


def enumerate_hsmm(params, log_b, censor_final_segment=True):
    """Every segmentation of one sequence: log-likelihood, state posteriors (T, K),
    segment-start posteriors (T, K), non-final and final duration counts (K, D),
    transition counts (K, K) and the best path (None when no path is possible)."""
    K, D = params.duration_logpmf.shape
    T = log_b.shape[0]
    logpmf = params.duration_logpmf
    final = log_survival(logpmf) if censor_final_segment else logpmf
    log_pi, log_A = _log(params.initial_probs), _log(params.transition_matrix)
    items = []
    for path in itertools.product(range(K), repeat=T):
        runs = runs_of(path)
        if any(d > D for _, d in runs):
            continue
        lp = log_pi[runs[0][0]] + log_b[np.arange(T), list(path)].sum()
        for i, (k, d) in enumerate(runs):
            last = i == len(runs) - 1
            lp += final[k, d - 1] if last else logpmf[k, d - 1] + log_A[k, runs[i + 1][0]]
        if lp > -np.inf:
            items.append((lp, path, runs))
    return _accumulate(items, T, K, D)


def enumerate_hmm(params, log_b):
    K, T = params.n_states, log_b.shape[0]
    log_pi, log_A = _log(params.initial_probs), _log(params.transition_matrix)
    items = []
    for path in itertools.product(range(K), repeat=T):
        p = list(path)
        lp = log_pi[p[0]] + log_b[np.arange(T), p].sum() + log_A[p[:-1], p[1:]].sum()
        if lp > -np.inf:
            items.append((lp, path, [(k, 1) for k in path]))
    return _accumulate(items, T, K, 1)


def _accumulate(items, T, K, D):
    gamma, starts = np.zeros((T, K)), np.zeros((T, K))
    dur, fin, trans = np.zeros((K, D)), np.zeros((K, D)), np.zeros((K, K))
    if not items:
        return -np.inf, gamma, starts, dur, fin, trans, {}
    scores = np.array([lp for lp, _, _ in items])
    ll = logsumexp(scores)
    for (_, path, runs), w in zip(items, np.exp(scores - ll), strict=True):
        gamma[np.arange(T), list(path)] += w
        t = 0
        for i, (k, d) in enumerate(runs):
            starts[t, k] += w
            (fin if i == len(runs) - 1 else dur)[k, d - 1] += w
            if i < len(runs) - 1:
                trans[k, runs[i + 1][0]] += w
            t += d
    return ll, gamma, starts, dur, fin, trans, {path: lp for lp, path, _ in items}


def best_path(path_scores: dict) -> np.ndarray:
    """The most probable path of an enumeration's ``{path: log-probability}``."""
    return np.array(max(path_scores, key=path_scores.get))
