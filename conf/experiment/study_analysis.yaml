# @package _global_
# The user-study analysis; its settings are the study group (conf/study/default.yaml,
# keys: hsmm_study.study.config.StudyConfig), e.g.
# hsmm-study experiment=study_analysis study.ratings=PATH study.scale_max=5
defaults:
  - /schema/experiment/study_analysis@experiment
