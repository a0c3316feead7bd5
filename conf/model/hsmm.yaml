# Explicit-duration HSMM (the paper's model).
defaults:
  - model_schema
  - _self_

kind: hsmm
