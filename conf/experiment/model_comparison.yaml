# @package _global_
# Four approaches (+ a mean-trajectory baseline) on random training batches.
# Keys: hsmm_study.config.ModelComparisonConfig
defaults:
  - /schema/experiment/model_comparison@experiment
