"""Which interaction is this? Compare one model per interaction on a partial leader sequence.

Two classifiers, both causal (a prefix of the leader is enough):

* ``majority_vote`` (the method): at every observed step each model scores the
  predictive log-likelihood increment ``log p(o_t | o_1..t-1)`` of its leader marginal; the
  model with the largest increment wins that step, and the interaction winning most steps
  is the answer.
* ``log_likelihood``: the model with the largest total ``log p(o_1..t)``.

Tie rules (deterministic): a step whose best increment is shared goes to the model listed
first in ``models``; models tied on votes are separated by their total log-likelihood, and a
remaining tie goes to the model listed first. A log-likelihood tie goes to the model listed
first.
"""

import math
from typing import NamedTuple

import numpy as np
import pandas as pd

from hsmm_study.interaction import CLASSIFIERS
from hsmm_study.interaction.prediction import check_dims, check_leader, check_params
from hsmm_study.models import gaussian, inference


class Classification(NamedTuple):
    """The winning interaction and every model's score (votes, or total log-likelihood)."""

    label: str
    scores: dict[str, float]
    classifier: str


def _leader_dims_for(params, leader_dims, n_leader_cols: int) -> np.ndarray:
    if leader_dims is None:
        if params.n_dims != n_leader_cols:
            raise ValueError(
                f"leader_dims=None needs a model over the leader only ({n_leader_cols} dims), "
                f"found a model over {params.n_dims} dims; pass leader_dims"
            )
        return np.arange(params.n_dims)
    return check_dims(leader_dims, params.n_dims, "leader_dims")


def step_log_likelihoods(params, leader, leader_dims=None) -> np.ndarray:
    """Per-step predictive log-likelihoods ``log p(o_t | o_1..t-1)`` (T,) of the leader marginal.

    ``leader_dims=None`` means ``params`` is a model over the leader dims only.
    """
    check_params(params)
    obs = np.asarray(leader, dtype=float)
    if obs.ndim != 2:
        raise ValueError(f"leader must be 2-D (T, d_leader), found shape {obs.shape}")
    dims = _leader_dims_for(params, leader_dims, obs.shape[1])
    obs = check_leader(obs, dims.size)
    leader_model = params.marginal(dims)
    log_emission = gaussian.log_density(obs, leader_model.means, leader_model.covariances)
    cumulative = inference.filter_states(leader_model, log_emission).log_likelihood
    return np.diff(cumulative, prepend=0.0)


def score_leader(params, leader, leader_dims=None) -> float:
    """Log-likelihood ``log p(o_1..T)`` of a (partial) leader sequence under ``params``."""
    return float(step_log_likelihoods(params, leader, leader_dims).sum())


def _check_models(models) -> list[str]:
    if not isinstance(models, dict) or not models:
        raise ValueError(
            f"models must be a non-empty dict {{interaction: params}}, found {models!r}"
        )
    names = list(models)
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"model names must be str, found {name!r} ({type(name).__name__})")
        check_params(models[name])
    return names


def _increments(models, leader, leader_dims) -> tuple[list[str], np.ndarray]:
    names = _check_models(models)
    rows = [step_log_likelihoods(models[name], leader, leader_dims) for name in names]
    return names, np.vstack(rows)  # (n_models, T)


def _vote(names: list[str], increments: np.ndarray) -> Classification:
    winners = np.argmax(increments, axis=0)  # first listed model wins a tied step
    votes = np.bincount(winners, minlength=len(names))
    totals = increments.sum(axis=1)
    best = max(range(len(names)), key=lambda i: (votes[i], totals[i], -i))
    scores = {name: float(v) for name, v in zip(names, votes, strict=True)}
    return Classification(label=names[best], scores=scores, classifier="majority_vote")


def _by_likelihood(names: list[str], increments: np.ndarray) -> Classification:
    totals = increments.sum(axis=1)
    best = int(np.argmax(totals))  # first listed model wins a tie
    scores = {name: float(v) for name, v in zip(names, totals, strict=True)}
    return Classification(label=names[best], scores=scores, classifier="log_likelihood")


#: Classifier name (:data:`hsmm_study.interaction.CLASSIFIERS`, in that order) -> function.
_CLASSIFIERS = dict(zip(CLASSIFIERS, (_vote, _by_likelihood), strict=True))


def _check_classifier(classifier: str) -> None:
    if classifier not in _CLASSIFIERS:
        raise ValueError(f"classifier must be one of {list(CLASSIFIERS)}, found {classifier!r}")


def classify(models, leader, leader_dims=None, classifier: str = "majority_vote"
             ) -> Classification:
    """Classify a (partial) leader sequence (T, d_l) with ``classifier`` (see the module
    docstring).

    ``models`` maps interaction names to params over the same joint observation, of which
    ``leader_dims`` are the leader's; ``leader_dims=None`` means the models are over the
    leader only.
    """
    _check_classifier(classifier)
    names, increments = _increments(models, leader, leader_dims)
    return _CLASSIFIERS[classifier](names, increments)


def majority_vote(models, leader, leader_dims=None) -> Classification:
    """The method's classifier: the interaction whose model wins most observed steps."""
    return classify(models, leader, leader_dims, classifier="majority_vote")


def log_likelihood_classifier(models, leader, leader_dims=None) -> Classification:
    """The interaction whose model gives the leader sequence the largest log-likelihood."""
    return classify(models, leader, leader_dims, classifier="log_likelihood")


def n_observed(fraction: float, n_frames: int) -> int:
    """Frames observed at ``fraction`` of a sequence of ``n_frames``: ``ceil(fraction * T)``."""
    is_number = isinstance(fraction, int | float | np.floating) and not isinstance(fraction, bool)
    if not (is_number and 0.0 < fraction <= 1.0):
        raise ValueError(f"observed fraction must be in (0, 1], found {fraction!r}")
    return max(1, math.ceil(round(fraction * n_frames, 9)))


def classify_prefixes(models, leader, fractions, leader_dims=None, classifiers=CLASSIFIERS
                      ) -> pd.DataFrame:
    """Labels of the prefixes ``leader[:ceil(f * T)]`` for every fraction ``f`` and classifier.

    The filter runs once per model over the whole sequence (it is causal, so a prefix's
    scores are the first steps of the full run). Returns a tidy frame with columns
    ``fraction, n_observed, classifier, label`` plus one ``score_<interaction>`` column per
    model.
    """
    classifiers, fractions = _check_prefix_request(fractions, classifiers)
    names, increments = _increments(models, leader, leader_dims)
    return pd.DataFrame(prefix_labels(names, increments, fractions, classifiers))


def _check_prefix_request(fractions, classifiers) -> tuple[list, list]:
    classifiers = list(classifiers)
    if not classifiers:
        raise ValueError(f"classifiers is empty; expected some of {list(CLASSIFIERS)}")
    for classifier in classifiers:
        _check_classifier(classifier)
    fractions = list(np.atleast_1d(np.asarray(fractions, dtype=float)))
    if not fractions:
        raise ValueError("fractions is empty; expected observed fractions in (0, 1]")
    return classifiers, fractions


def prefix_labels(names, increments, fractions, classifiers=CLASSIFIERS) -> list[dict]:
    """The rows of :func:`classify_prefixes` from the models' per-step increments
    ``(n_models, T)`` (:func:`step_log_likelihoods` of each model in ``names`` order), for
    callers that score one sequence under the same model more than once."""
    classifiers, fractions = _check_prefix_request(fractions, classifiers)
    names = list(names)
    increments = np.asarray(increments, dtype=float)
    if increments.ndim != 2 or increments.shape[0] != len(names):
        raise ValueError(f"increments must have shape ({len(names)}, T) for models {names}, "
                         f"found {increments.shape}")
    n_frames = increments.shape[1]
    rows = []
    for fraction in fractions:
        n = n_observed(float(fraction), n_frames)
        for classifier in classifiers:
            result = _CLASSIFIERS[classifier](names, increments[:, :n])
            row = {
                "fraction": float(fraction),
                "n_observed": n,
                "classifier": classifier,
                "label": result.label,
            }
            row.update({f"score_{name}": result.scores[name] for name in names})
            rows.append(row)
    return rows
