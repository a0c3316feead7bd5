# Preprocessed Bütepage human-robot data (traj_data.npz).
# Keys match hsmm_study.data.config.BuetepageHRDatasetConfig.
name: buetepage_hr
root: ../shared/data/buetepage_hr
file: traj_data.npz
rate_hz: 40.0
trim_inactive: false
min_length: 2
