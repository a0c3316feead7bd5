# Your own recordings in the tidy format (docs/data.md): set path, leader, rate_hz (and
# follower; [] for leader-only data).
# Keys and defaults: hsmm_study.data.tidy.TidyDatasetConfig.
defaults:
  - /schema/dataset/tidy@_here_
  - _self_

name: tidy
