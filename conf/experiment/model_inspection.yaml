# @package _global_
# Keys: hsmm_study.config.ModelInspectionConfig
defaults:
  - /experiment/model_inspection_schema@experiment
