# Built-in synthetic interactions (the default; no download needed).
# Keys and defaults: hsmm_study.data.synthetic.SyntheticDatasetConfig (rest_seconds 0.1:
# 0.8 before 2026-12; NuiSI starts moving at once).
defaults:
  - /schema/dataset/synthetic@_here_
  - _self_

name: synthetic
