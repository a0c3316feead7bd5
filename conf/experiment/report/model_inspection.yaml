# @package _global_
# The report's trained-model inspection (`make reproduce`, conf/reproduce/plan.yaml): NuiSI;
# the plan runs it for the handshake and the rocket fist bump (experiment.interaction).
defaults:
  - /schema/experiment/model_inspection@experiment
  - override /dataset: nuisi
