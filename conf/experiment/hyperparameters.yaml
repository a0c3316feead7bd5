# @package _global_
# Keys: hsmm_study.config.HyperparametersConfig
defaults:
  - /schema/experiment/hyperparameters@experiment
