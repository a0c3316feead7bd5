# @package _global_
# Keys: hsmm_study.config.HyperparametersConfig
defaults:
  - /experiment/hyperparameters_schema@experiment
