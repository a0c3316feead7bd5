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
#: after an EM phase, a state whose duration pmf puts more than TAIL_MASS on its last
#: TAIL_DURATIONS allowed durations makes EM continue with max_duration x GROWTH_FACTOR
TAIL_MASS = 1e-6
TAIL_DURATIONS = 5
GROWTH_FACTOR = 1.5
#: at most this many growth rounds per fit (each may add up to n_iter iterations)
MAX_GROWTH_ROUNDS = 6
#: one round grows max_duration to at most this factor (see _gaussian_reach)
MAX_GROWTH_JUMP = 4


def _gaussian_reach(duration_logpmf: np.ndarray, n_std: float = 6.0) -> int:
    """``ceil(mean + n_std * std)`` of the normals whose discretised, truncated log-pmfs are
    the rows of ``duration_logpmf`` (a row is a quadratic in d: its least-squares fit over
    the finite entries gives mean and std back); 0 for a row that is not concave (no
    normal to extend)."""
    reach = 0
    d = np.arange(1, duration_logpmf.shape[1] + 1, dtype=float)
    for row in duration_logpmf:
        finite = np.isfinite(row)
        if finite.sum() < 3:
            continue
        quadratic, linear, _ = np.polyfit(d[finite], row[finite], 2)
        if not quadratic < 0:
            continue
        std = np.sqrt(-0.5 / quadratic)
        mean = linear * std ** 2
        reach = max(reach, math.ceil(mean + n_std * std))
    return reach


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
    :class:`~hsmm_study.models.hmm.GaussianHMM` plus ``max_duration`` and
    ``duration_model`` ("gaussian", the reference, or "nonparametric").

    ``max_duration`` given is a hard cap. ``None`` (default) starts from
    :func:`default_max_duration`: ``ceil(2 m + 5 s)`` for the mean ``m`` and standard
    deviation ``s`` of the k-bins segment lengths (demo length / ``n_states``), capped by
    the longest training demo; then, with Gaussian durations, whenever an EM phase ends with
    a state putting more than ``TAIL_MASS`` (1e-6) of its pmf on its last
    ``TAIL_DURATIONS`` (5) durations, EM continues with ``ceil(1.5 * max_duration)`` (or
    the heavy states' fitted reach, at most ``MAX_GROWTH_JUMP`` times larger), at most
    ``MAX_GROWTH_ROUNDS`` (6) times, and with complete final segments never beyond the
    longest demo (:meth:`_grown_max_duration`). The value used at the end is
    ``max_duration_``.

    With ``left_to_right`` state k only goes to k+1, and the last state back to the first
    (a successor is required without self-transitions; a demo's final segment is censored,
    so this is rarely used).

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
            state["duration_logpmf"], self.censor_final_segment, with_start_probs=False,
        )

    def _m_step(self, post, state, n_sequences, grow_to=None) -> dict:
        pi, A = self._m_step_start(post, state, n_sequences)
        old = state["duration_logpmf"]
        final = post.censored_counts  # final segments: censored, or complete
        if self.censor_final_segment:
            final = spread_censored(final, old)
        counts = post.duration_counts + final
        if grow_to is None:
            logpmf = self.duration_model_.m_step(counts, old)
        else:  # the best pmf of the larger family for these counts (a new model)
            extra = grow_to - old.shape[1]
            logpmf = self.duration_model_.m_step(
                np.pad(counts, ((0, 0), (0, extra))),
                np.pad(old, ((0, 0), (0, extra)), constant_values=-np.inf),
                never_worse=False)
        return {"initial_probs": pi, "transition_matrix": A, "duration_logpmf": logpmf}

    def _max_duration_of(self, state: dict) -> int:
        return int(state["duration_logpmf"].shape[1])

    def _grown_max_duration(self, state: dict, lengths: np.ndarray, rounds: int) -> int | None:
        """``ceil(GROWTH_FACTOR * max_duration)`` when a state's pmf puts more than
        ``TAIL_MASS`` on its last ``TAIL_DURATIONS`` durations (the cap, not the data,
        would decide its segment lengths), else ``None``. Only for Gaussian durations (a
        non-parametric pmf cannot extend itself into durations without counts), at most
        ``MAX_GROWTH_ROUNDS`` times; with complete final segments never beyond the longest
        demo (no segment can be longer), with censored ones beyond it (a censored final
        segment can last longer than its demo). A max_duration given as hyperparameter is
        kept (logged)."""
        logpmf = state["duration_logpmf"]
        current = logpmf.shape[1]
        tail = np.exp(logpmf[:, -TAIL_DURATIONS:]).sum(axis=1)
        if not isinstance(self.duration_model_, GaussianDurations) or tail.max() <= TAIL_MASS:
            return None
        states = np.flatnonzero(tail > TAIL_MASS).tolist()
        if self.max_duration is not None:
            logger.info("states %s put up to %.3g of their duration mass on the last %d of "
                        "max_duration=%d (given, so kept; max_duration=None grows it)",
                        states, tail.max(), TAIL_DURATIONS, current)
            return None
        if rounds >= MAX_GROWTH_ROUNDS:
            logger.warning("states %s put up to %.3g of their duration mass on the last %d "
                           "of max_duration=%d after %d growth rounds (the most allowed); "
                           "keeping it", states, tail.max(), TAIL_DURATIONS, current, rounds)
            return None
        wanted = max(math.ceil(GROWTH_FACTOR * current),
                     min(_gaussian_reach(logpmf[states]), MAX_GROWTH_JUMP * current))
        if not self.censor_final_segment:
            wanted = min(wanted, int(np.max(lengths)))
        if wanted <= current:
            logger.info("states %s put up to %.3g of their duration mass on the last %d of "
                        "max_duration=%d, which is already the longest training demo",
                        states, tail.max(), TAIL_DURATIONS, current)
            return None
        logger.info("states %s put up to %.3g of their duration mass on the last %d of "
                    "max_duration=%d: continuing EM with max_duration=%d", states,
                    tail.max(), TAIL_DURATIONS, current, wanted)
        return wanted

    def fit(self, X, lengths=None):
        """Estimate the parameters by EM; returns ``self``. The max_duration used at the
        end (the hyperparameter or its default, possibly grown) is ``max_duration_``."""
        super().fit(X, lengths)
        self.max_duration_ = int(self.params_.max_duration)
        return self

    def _n_duration_parameters(self) -> int:
        k, d = self.params_.duration_logpmf.shape
        return 2 * k if isinstance(self.duration_model_, GaussianDurations) else k * (d - 1)

    def _inference_kwargs(self) -> dict:
        return {"censor_final_segment": bool(self.censor_final_segment)}
