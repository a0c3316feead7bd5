# @package _global_
# The report's model selection (`make reproduce`, conf/reproduce/plan.yaml): NuiSI.
defaults:
  - /schema/experiment/hyperparameters@experiment
  - override /dataset: nuisi
# The grid reaches past the states the scores favour on NuiSI (8 was the top of the old
# grid and the optimum of most interactions), so that an optimum at its edge shows.
experiment:
  n_states_grid: [2, 3, 4, 5, 6, 8, 10, 12, 16]
