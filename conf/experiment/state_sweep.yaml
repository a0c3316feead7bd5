# @package _global_
# A saved sweep: the model comparison over states and reg, one job per setting.
#   hsmm-study -m experiment=state_sweep hydra.sweep.dir=multirun/state_sweep
#   hsmm-study collect multirun/state_sweep
# Keys: hsmm_study.config.ModelComparisonConfig
defaults:
  - /schema/experiment/model_comparison@experiment

experiment:
  approaches: [hsmm, hmm, mean_trajectory]

hydra:
  sweeper:
    params:
      model.n_states: 3,4,6,8
      model.reg: 1e-2,1e-3
