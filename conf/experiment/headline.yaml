# @package _global_
# The default job (`hsmm-study` without arguments): model comparison, classifier accuracy
# and the noise test on the built-in synthetic data. Keys: hsmm_study.config.HeadlineConfig
defaults:
  - /schema/experiment/headline@experiment

n_jobs: -1   # repeats in parallel on every core (never more processes than repeats)
