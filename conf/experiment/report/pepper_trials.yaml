# @package _global_
# The report's simulated Pepper trials (`make reproduce`, conf/reproduce/plan.yaml): NuiSI,
# every test demonstration at every placement of conf/sim/default.yaml.
defaults:
  - /schema/experiment/pepper_trials@experiment
  - override /dataset: nuisi
