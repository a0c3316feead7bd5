"""Hand-built models and brute-force oracles for the interaction tests (no library filter)."""

import itertools

import numpy as np
from scipy.stats import multivariate_normal

from hsmm_study.models.params import HMMParams, HSMMParams


def random_spd(dim: int, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    a = rng.normal(size=(dim, dim))
    return scale * (a @ a.T / dim + 0.5 * np.eye(dim))


def random_hmm(n_states: int, n_dims: int, rng: np.random.Generator, spread: float = 2.0):
    transition = rng.dirichlet(np.ones(n_states), size=n_states)
    return HMMParams(
        initial_probs=rng.dirichlet(np.ones(n_states)),
        transition_matrix=transition,
        means=spread * rng.normal(size=(n_states, n_dims)),
        covariances=np.stack([random_spd(n_dims, rng) for _ in range(n_states)]),
    )


def random_hsmm(n_states: int, n_dims: int, max_duration: int, rng: np.random.Generator):
    transition = rng.uniform(0.2, 1.0, size=(n_states, n_states))
    np.fill_diagonal(transition, 0.0)
    transition /= transition.sum(axis=1, keepdims=True)
    return HSMMParams(
        initial_probs=rng.dirichlet(np.ones(n_states)),
        transition_matrix=transition,
        means=2.0 * rng.normal(size=(n_states, n_dims)),
        covariances=np.stack([random_spd(n_dims, rng) for _ in range(n_states)]),
        duration_logpmf=np.log(rng.dirichlet(np.ones(max_duration), size=n_states)),
    )


def emission_densities(params, obs: np.ndarray) -> np.ndarray:
    """(T, K) densities with scipy, independent of the package's Gaussian code."""
    return np.column_stack(
        [
            multivariate_normal(params.means[k], params.covariances[k]).pdf(obs).reshape(-1)
            for k in range(params.n_states)
        ]
    )


def _path_weight(params, path, dens) -> float:
    """Joint probability of a state path and the observations (HSMM: right-censored)."""
    weight = params.initial_probs[path[0]] * dens[0, path[0]]
    for t in range(1, len(path)):
        weight *= dens[t, path[t]]
    if not isinstance(params, HSMMParams):
        for t in range(1, len(path)):
            weight *= params.transition_matrix[path[t - 1], path[t]]
        return weight
    pmf = np.exp(params.duration_logpmf)
    runs = [(k, len(list(g))) for k, g in itertools.groupby(path)]
    for i, (k, d) in enumerate(runs):
        last = i == len(runs) - 1
        weight *= pmf[k, d - 1 :].sum() if last else (pmf[k, d - 1] if d <= pmf.shape[1] else 0.0)
        if not last:
            weight *= params.transition_matrix[k, runs[i + 1][0]]
    return weight


def brute_force_filter(params, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``p(s_t | o_1..t)`` (T, K) and ``log p(o_1..t)`` (T,) by enumerating every path."""
    dens = emission_densities(params, obs)
    n_steps, n_states = dens.shape
    probs = np.zeros((n_steps, n_states))
    log_lik = np.zeros(n_steps)
    for t in range(n_steps):
        for path in itertools.product(range(n_states), repeat=t + 1):
            probs[t, path[-1]] += _path_weight(params, path, dens[: t + 1])
        log_lik[t] = np.log(probs[t].sum())
        probs[t] /= probs[t].sum()
    return probs, log_lik


def brute_force_gmr(params, obs, state_probs, leader_dims, follower_dims):
    """Mixture mean and covariance via E[y y^T] - E[y] E[y]^T with explicit solves."""
    l, f = np.asarray(leader_dims), np.asarray(follower_dims)
    n_steps, d_f = obs.shape[0], f.size
    mean = np.zeros((n_steps, d_f))
    second = np.zeros((n_steps, d_f, d_f))
    for k in range(params.n_states):
        mu, cov = params.means[k], params.covariances[k]
        s_ll, s_fl, s_ff = cov[np.ix_(l, l)], cov[np.ix_(f, l)], cov[np.ix_(f, f)]
        cond_cov = s_ff - s_fl @ np.linalg.solve(s_ll, s_fl.T)
        for t in range(n_steps):
            m = mu[f] + s_fl @ np.linalg.solve(s_ll, obs[t] - mu[l])
            mean[t] += state_probs[t, k] * m
            second[t] += state_probs[t, k] * (cond_cov + np.outer(m, m))
    cov = second - np.einsum("ti,tj->tij", mean, mean)
    return mean, cov


def sample_hmm(params: HMMParams, n_steps: int, rng: np.random.Generator) -> np.ndarray:
    """Observations of one HMM path (a plain sampler written for the tests)."""
    state = rng.choice(params.n_states, p=params.initial_probs)
    out = np.empty((n_steps, params.n_dims))
    for t in range(n_steps):
        if t:
            state = rng.choice(params.n_states, p=params.transition_matrix[state])
        out[t] = rng.multivariate_normal(params.means[state], params.covariances[state])
    return out
