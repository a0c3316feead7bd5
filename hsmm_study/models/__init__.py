"""HMM and explicit-duration HSMM with full-covariance Gaussian emissions.

What a notebook needs is importable from here: the estimators
(``GaussianHSMM``, ``GaussianHMM``: scikit-learn style ``fit(X, lengths)``,
``get_params``/``set_params``), their fitted parameters (``HSMMParams``, ``HMMParams``),
the inference functions (``log_emission``, ``forward``, ``posteriors``, ``viterbi``,
``filter_states``, ``filter_init``/``filter_step``, ``score``, ``sample``, ...) and
``select_n_states``. They load on first use, so that importing the constants below (as
the config schemas do) stays light.

Modules: ``params`` (frozen parameters), ``gaussian`` (log-densities, marginals,
conditioning), ``durations`` (duration pmfs and their M-steps), ``inference`` (pure
forward/backward, posteriors, Viterbi, sampling, online filter), ``exactness`` (when the
fast scaled passes are exact, and the log-space fallback), ``_kernels`` (the compiled
recursions), ``em`` (shared EM machinery), ``estimator`` (scikit-learn's conventions),
``lazy`` (exports loaded on first use), ``hmm`` / ``hsmm`` (the estimators), ``selection``
(number of states).
"""

from hsmm_study.lazy import lazy_exports

#: ``reg_scale`` values: ``reg`` relative to each dimension's training variance, or absolute
REG_SCALES = ("data", "absolute")
#: ``reg_schedule`` values: a fixed prior on the covariances of strength ``reg`` (MAP, EM
#: monotone), or ``reg`` added at the k-bins initialisation and ``reg**2`` per M-step (the
#: reference implementation, pbdlib; not monotone)
REG_SCHEDULES = ("constant", "init_then_squared")
#: ``duration_model`` values of the HSMM (``durations.DURATION_MODELS``, in this order).
DURATION_MODEL_NAMES = ("gaussian", "nonparametric")

_INFERENCE = ("log_emission", "forward", "backward", "posteriors", "score", "viterbi",
              "segments", "filter_states", "filter_init", "filter_step", "sample",
              "FilterResult", "FilterState", "ForwardResult", "HMMPosteriors",
              "HSMMPosteriors", "ViterbiResult", "Sample")
#: Names loaded on first use: name -> the submodule defining it.
_LAZY = {
    "GaussianHMM": "hmm",
    "GaussianHSMM": "hsmm",
    "default_max_duration": "hsmm",
    "HMMParams": "params",
    "HSMMParams": "params",
    "ConvergenceMonitor": "em",
    "select_n_states": "selection",
    **dict.fromkeys(_INFERENCE, "inference"),
}

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)

__all__ = ["DURATION_MODEL_NAMES", "REG_SCALES", "REG_SCHEDULES", *_LAZY]
