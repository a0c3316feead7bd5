# Preprocessed NuiSI human-human data (traj_data.npz); see data/README.md.
# Keys and defaults: hsmm_study.data.nuisi.NuisiDatasetConfig.
defaults:
  - /schema/dataset/nuisi@_here_
  - _self_

name: nuisi
