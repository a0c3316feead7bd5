# @package _global_
# Keys: hsmm_study.config.ModelInspectionConfig
defaults:
  - /schema/experiment/model_inspection@experiment
