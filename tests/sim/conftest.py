"""Helpers of the simulation tests: small left-right HSMMs built without EM."""

import numpy as np

from hsmm_study.models.params import HSMMParams


def segmented_params(X, lengths, n_states: int, max_duration: int = 40, reg: float = 1e-3):
    """A left-right HSMM from an equal-length segmentation of every sequence.

    Each state's Gaussian is the sample mean and covariance (+ ``reg``) of its segments; its
    duration pmf is a discretised Gaussian around the segments' mean length.
    """
    X = np.asarray(X, dtype=float)
    labels = []
    for n in lengths:
        labels.append(np.minimum((np.arange(n) * n_states) // n, n_states - 1))
    labels = np.concatenate(labels)
    means = np.stack([X[labels == k].mean(axis=0) for k in range(n_states)])
    covariances = np.stack(
        [np.cov(X[labels == k].T) + reg * np.eye(X.shape[1]) for k in range(n_states)]
    )
    transition = np.zeros((n_states, n_states))
    for k in range(n_states - 1):
        transition[k, k + 1] = 1.0
    transition[-1, -2] = 1.0
    initial = np.zeros(n_states)
    initial[0] = 1.0
    mean_length = np.mean(lengths) / n_states
    d = np.arange(1, max_duration + 1)
    logpmf = -0.5 * ((d - mean_length) / max(0.3 * mean_length, 1.0)) ** 2
    logpmf -= np.logaddexp.reduce(logpmf)
    return HSMMParams(initial, transition, means, covariances, np.tile(logpmf, (n_states, 1)))
