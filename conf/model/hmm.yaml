# Gaussian HMM with the same hyperparameters (geometric durations).
defaults:
  - model_schema
  - _self_

kind: hmm
