# @package _global_
# Keys: hsmm_study.config.NoiseTestConfig
defaults:
  - /experiment/noise_test_schema@experiment
