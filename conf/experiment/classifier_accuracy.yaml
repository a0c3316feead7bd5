# @package _global_
# Keys: hsmm_study.config.ClassifierAccuracyConfig
defaults:
  - /schema/experiment/classifier_accuracy@experiment
