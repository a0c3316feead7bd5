# Explicit-duration HSMM (the reference model).
defaults:
  - model_schema
  - _self_

kind: hsmm
