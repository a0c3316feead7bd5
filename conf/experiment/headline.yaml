# @package _global_
# Keys: hsmm_study.config.HeadlineConfig
defaults:
  - /experiment/headline_schema@experiment
