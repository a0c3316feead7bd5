# @package _global_
# The report's user-study analysis (`make reproduce`, conf/reproduce/plan.yaml): the
# simulated example study of conf/study/default.yaml.
defaults:
  - /schema/experiment/study_analysis@experiment
