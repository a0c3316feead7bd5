# @package _global_
# Keys: hsmm_study.config.ModelComparisonConfig
defaults:
  - /experiment/model_comparison_schema@experiment
