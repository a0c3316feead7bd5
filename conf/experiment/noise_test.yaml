# @package _global_
# Keys: hsmm_study.config.NoiseTestConfig
defaults:
  - /schema/experiment/noise_test@experiment
