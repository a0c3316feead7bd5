"""HMM and explicit-duration HSMM with full-covariance Gaussian emissions.

``params`` (frozen parameters), ``gaussian`` (log-densities, marginals, conditioning),
``durations`` (duration pmfs and their M-steps), ``inference`` (pure forward/backward,
posteriors, Viterbi, sampling, online filter), ``em`` (shared EM machinery), ``hmm`` /
``hsmm`` (the estimators), ``selection`` (number of states).
"""
