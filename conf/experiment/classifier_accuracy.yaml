# @package _global_
# Keys: hsmm_study.config.ClassifierAccuracyConfig
defaults:
  - /experiment/classifier_accuracy_schema@experiment
