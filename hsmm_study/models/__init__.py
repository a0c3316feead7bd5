"""HMM and explicit-duration HSMM with full-covariance Gaussian emissions.

``params`` (frozen parameters), ``gaussian`` (log-densities, marginals, conditioning),
``durations`` (duration pmfs and their M-steps), ``inference`` (pure forward/backward,
posteriors, Viterbi, sampling, online filter), ``em`` (shared EM machinery), ``hmm`` /
``hsmm`` (the estimators), ``selection`` (number of states).
"""

#: ``reg_scale`` values: ``reg`` relative to each dimension's training variance, or absolute
REG_SCALES = ("data", "absolute")
#: ``reg_schedule`` values: a fixed prior on the covariances of strength ``reg`` (MAP, EM
#: monotone), or ``reg`` added at the k-bins initialisation and ``reg**2`` per M-step (the
#: reference implementation, pbdlib; not monotone)
REG_SCHEDULES = ("constant", "init_then_squared")
#: ``duration_model`` values of the HSMM (``durations.DURATION_MODELS``, in this order).
DURATION_MODEL_NAMES = ("gaussian", "nonparametric")
