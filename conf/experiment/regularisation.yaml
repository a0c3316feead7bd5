# @package _global_
# Keys: hsmm_study.config.RegularisationConfig
defaults:
  - /experiment/regularisation_schema@experiment
