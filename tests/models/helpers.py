"""Small random models shared by the model tests."""

import numpy as np

from hsmm_study.models.durations import gaussian_logpmf
from hsmm_study.models.params import HMMParams, HSMMParams


def random_covariances(rng, n_states, n_dims, scale=1.0):
    M = rng.normal(size=(n_states, n_dims, n_dims))
    return scale * (np.einsum("kij,klj->kil", M, M) / n_dims + 0.5 * np.eye(n_dims))


def random_hmm(rng, n_states=3, n_dims=2):
    A = rng.random((n_states, n_states)) + 0.1
    A /= A.sum(axis=1, keepdims=True)
    pi = rng.random(n_states) + 0.1
    return HMMParams(pi / pi.sum(), A, rng.normal(size=(n_states, n_dims)),
                     random_covariances(rng, n_states, n_dims))


def random_hsmm(rng, n_states=3, n_dims=2, max_duration=4):
    A = rng.random((n_states, n_states)) + 0.1
    if n_states > 1:  # one state renews itself; otherwise no self-transitions
        np.fill_diagonal(A, 0.0)
    A /= A.sum(axis=1, keepdims=True)
    pi = rng.random(n_states) + 0.1
    logpmf = np.log(rng.dirichlet(np.ones(max_duration), size=n_states))
    return HSMMParams(pi / pi.sum(), A, rng.normal(size=(n_states, n_dims)),
                      random_covariances(rng, n_states, n_dims), logpmf)


def left_to_right_hsmm(n_dims=2, n_states=3, mean_durations=(12.0, 20.0, 15.0),
                       std_durations=(2.0, 3.0, 2.0), max_duration=40, spacing=4.0):
    A = np.zeros((n_states, n_states))
    for k in range(n_states - 1):
        A[k, k + 1] = 1.0
    A[-1, 0] = 1.0
    pi = np.zeros(n_states)
    pi[0] = 1.0
    means = np.zeros((n_states, n_dims))
    means[:, 0] = spacing * np.arange(n_states)
    means[:, 1:] = -spacing * np.arange(n_states)[:, None] / 2
    covs = np.tile(0.3 * np.eye(n_dims), (n_states, 1, 1))
    return HSMMParams(pi, A, means, covs,
                      gaussian_logpmf(mean_durations, std_durations, max_duration))


def sample_left_to_right_demos(params, n_demos, rng):
    """Demos that pass once through the states 0 … K-1 with durations from the pmf."""
    pmf = np.exp(params.duration_logpmf)
    pmf /= pmf.sum(axis=1, keepdims=True)
    chol = np.linalg.cholesky(params.covariances)
    demos, paths = [], []
    for _ in range(n_demos):
        durations = [1 + rng.choice(params.max_duration, p=pmf[k])
                     for k in range(params.n_states)]
        states = np.repeat(np.arange(params.n_states), durations)
        z = rng.standard_normal((states.size, params.n_dims))
        demos.append(params.means[states] + np.einsum("tij,tj->ti", chol[states], z))
        paths.append(states)
    return np.vstack(demos), np.array([len(p) for p in paths]), np.concatenate(paths)
