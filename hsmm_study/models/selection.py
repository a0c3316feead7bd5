"""Choosing the number of states: train log-likelihood, BIC and held-out log-likelihood."""

import logging

import numpy as np
import pandas as pd

from hsmm_study.models.hmm import GaussianHMM
from hsmm_study.models.hsmm import GaussianHSMM

logger = logging.getLogger(__name__)

MODEL_CLASSES = {"hmm": GaussianHMM, "hsmm": GaussianHSMM}


def select_n_states(
    X,
    lengths,
    n_states_values,
    model="hsmm",
    X_val=None,
    lengths_val=None,
    **model_kwargs,
) -> pd.DataFrame:
    """Fit one model per ``n_states`` and return a tidy table ``(n_states, metric, value)``.

    Metrics: ``log_likelihood`` (train), ``n_parameters``, ``bic`` and, when validation
    sequences are given, ``heldout_log_likelihood``; also ``n_iter`` and ``converged``.
    ``bic = -2 log L + p log N`` with N the number of training frames and p the free
    parameters (:meth:`~hsmm_study.models.em.GaussianEMModel.n_parameters`):
    ``K*D + K*D*(D+1)/2`` emission parameters, ``K-1`` initial probabilities, per row of
    the transition matrix its number of free entries minus one (``K-1`` for the HMM,
    ``K-2`` for the HSMM's zero diagonal; 1 and 0 per row for strict left-to-right), and
    ``2K`` Gaussian or ``K*(max_duration-1)`` non-parametric duration parameters.
    ``model`` is "hmm" or "hsmm"; ``model_kwargs`` go to its constructor.
    """
    if model not in MODEL_CLASSES:
        raise ValueError(f"model must be one of {sorted(MODEL_CLASSES)}, found {model!r}")
    values = list(np.atleast_1d(n_states_values))
    if not values:
        raise ValueError("n_states_values is empty; expected at least one number of states")
    if lengths_val is not None and X_val is None:
        raise ValueError("lengths_val was given without X_val")
    n_frames = np.asarray(X).shape[0]
    rows = []
    for k in values:
        fitted = MODEL_CLASSES[model](int(k), **model_kwargs).fit(X, lengths)
        ll = fitted.score(X, lengths)
        p = fitted.n_parameters()
        metrics = {
            "log_likelihood": ll,
            "n_parameters": float(p),
            "bic": -2.0 * ll + p * np.log(n_frames),
            "n_iter": float(fitted.monitor_.n_iter),
            "converged": float(fitted.monitor_.converged),
        }
        if X_val is not None:
            metrics["heldout_log_likelihood"] = fitted.score(X_val, lengths_val)
        logger.info("n_states=%d: %s", k, metrics)
        rows.extend({"n_states": int(k), "metric": m, "value": float(v)}
                    for m, v in metrics.items())
    return pd.DataFrame(rows, columns=["n_states", "metric", "value"])
