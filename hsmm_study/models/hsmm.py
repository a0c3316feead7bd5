"""Full-covariance Gaussian explicit-duration HSMM trained by HSMM Baum-Welch."""

import logging
import math

import numpy as np

from hsmm_study.models import inference
from hsmm_study.models.durations import (
    GaussianDurations,
    make_duration_model,
    spread_censored,
)
from hsmm_study.models.em import OFF_PATH_MASS, GaussianEMModel, _check_int
from hsmm_study.models.params import HSMMParams

logger = logging.getLogger(__name__)

#: default max_duration: MAX_DURATION_FACTOR x the mean k-bins segment length plus
#: MAX_DURATION_SPREAD of their standard deviations, capped by the longest training demo
MAX_DURATION_FACTOR = 2.0
MAX_DURATION_SPREAD = 5.0


def default_max_duration(lengths, n_states: int) -> int:
    """The longest segment the model allows when ``max_duration=None``, from the training
    demo lengths: ``ceil(MAX_DURATION_FACTOR * m + MAX_DURATION_SPREAD * s)`` for the mean
    ``m`` and standard deviation ``s`` of the k-bins segment lengths (``length / n_states``),
    capped by the longest demo (no segment can be longer)."""
    lengths = np.asarray(lengths, dtype=float)
    bins = lengths / n_states
    wanted = math.ceil(MAX_DURATION_FACTOR * bins.mean() + MAX_DURATION_SPREAD * bins.std())
    return int(max(1, min(wanted, lengths.max())))


class GaussianHSMM(GaussianEMModel):
    """Explicit-duration Gaussian HSMM (zero self-transitions, durations 1 … max_duration).

    EM re-estimates the duration pmfs from the expected segment durations (a censored final
    segment spreads over d >= its observed length in proportion to p(d)). Parameters as
    :class:`~hsmm_study.models.hmm.GaussianHMM` plus ``max_duration`` (``None``: three
    times the mean training demo length over ``n_states``) and ``duration_model``
    ("gaussian", the reference, or "nonparametric"). With ``left_to_right`` state k only
    goes to k+1, and the last state back to the first (a successor is required without
    self-transitions; a demo's final segment is censored, so this is rarely used).

    ``censor_final_segment=True`` (the default) treats each training demo's last segment
    as still running at its last frame (its duration is only bounded from below, so the
    last state's fitted duration comes out long, and an HSMM with geometric durations is
    exactly the HMM); ``False`` takes demos to be complete, so the last segment ends at
    the last frame, for EM and for :meth:`score`, :meth:`predict`, :meth:`predict_proba`.
    The online filters are the same either way.
    """

    _params_class = HSMMParams

    def __init__(self, n_states, n_iter=40, tol=1e-4, reg=1e-2, max_duration=None,
                 duration_model="gaussian", left_to_right=False, random_state=None,
                 censor_final_segment=True, reg_scale="data", reg_schedule="constant"):
        super().__init__(n_states, n_iter=n_iter, tol=tol, reg=reg,
                         left_to_right=left_to_right, random_state=random_state,
                         reg_scale=reg_scale, reg_schedule=reg_schedule)
        self.max_duration = max_duration
        self.duration_model = duration_model
        self.censor_final_segment = censor_final_segment

    def _validate_hyperparameters(self) -> None:
        super()._validate_hyperparameters()
        if self.max_duration is not None:
            _check_int(self.max_duration, "max_duration", 1)
        if not isinstance(self.censor_final_segment, bool | np.bool_):
            raise ValueError("censor_final_segment must be True or False, found "
                             f"{self.censor_final_segment!r}")
        if isinstance(self.duration_model, str):
            self.duration_model_ = make_duration_model(self.duration_model)
        elif hasattr(self.duration_model, "m_step") and hasattr(self.duration_model,
                                                                "from_lengths"):
            self.duration_model_ = self.duration_model
        else:
            raise ValueError(
                "duration_model must be 'gaussian', 'nonparametric' or a duration model "
                f"object, found {self.duration_model!r}"
            )

    def _initial_state(self, bin_lengths, starts, ends) -> dict:
        max_duration = self.max_duration
        if max_duration is None:
            max_duration = default_max_duration(ends - starts, self.n_states)
            logger.info("max_duration=%d from the training demo lengths (%g x mean + %g sd "
                        "of the k-bins segment lengths, at most the longest demo)",
                        max_duration, MAX_DURATION_FACTOR, MAX_DURATION_SPREAD)
        logpmf = self.duration_model_.from_lengths(list(bin_lengths.T), max_duration)
        return {"initial_probs": self._initial_probs(),
                "transition_matrix": self._initial_transitions(bin_lengths.mean(axis=0)),
                "duration_logpmf": logpmf}

    def _initial_transitions(self, mean_bin_lengths: np.ndarray) -> np.ndarray:
        """k -> k+1 (the last state -> the first), plus off-path mass unless strict."""
        k = self.n_states
        if k == 1:
            return np.ones((1, 1))
        A = np.zeros((k, k))
        A[np.arange(k), (np.arange(k) + 1) % k] = 1.0
        if not self.left_to_right:
            A = (1.0 - OFF_PATH_MASS) * A + OFF_PATH_MASS * (1.0 - np.eye(k)) / (k - 1)
        return A

    def _e_step(self, log_b, starts, ends, state):
        return inference.hsmm_posteriors_arrays(
            log_b, starts, ends, state["initial_probs"], state["transition_matrix"],
            state["duration_logpmf"], self.censor_final_segment,
        )

    def _m_step(self, post, state, n_sequences) -> dict:
        pi, A = self._m_step_start(post, state, n_sequences)
        old = state["duration_logpmf"]
        final = post.censored_counts  # final segments: censored, or complete
        if self.censor_final_segment:
            final = spread_censored(final, old)
        counts = post.duration_counts + final
        return {"initial_probs": pi, "transition_matrix": A,
                "duration_logpmf": self.duration_model_.m_step(counts, old)}

    def _n_duration_parameters(self) -> int:
        k, d = self.params_.duration_logpmf.shape
        return 2 * k if isinstance(self.duration_model_, GaussianDurations) else k * (d - 1)

    def _inference_kwargs(self) -> dict:
        return {"censor_final_segment": bool(self.censor_final_segment)}
