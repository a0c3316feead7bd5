# Preprocessed NuiSI human-human data (traj_data.npz); see data/README.md.
# Keys match hsmm_study.data.config.NuisiDatasetConfig.
name: nuisi
root: ../shared/data/nuisi
file: traj_data.npz
rate_hz: 29.4
filter_glitches: false
max_jump: 0.2
min_length: 2
