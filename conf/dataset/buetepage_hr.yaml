# Preprocessed Bütepage human-robot data (traj_data.npz).
# Keys and defaults: hsmm_study.data.buetepage.BuetepageHRDatasetConfig.
defaults:
  - /schema/dataset/buetepage_hr@_here_
  - _self_

name: buetepage_hr
