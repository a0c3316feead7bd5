# @package _global_
# Keys: hsmm_study.config.RegularisationConfig
defaults:
  - /schema/experiment/regularisation@experiment
