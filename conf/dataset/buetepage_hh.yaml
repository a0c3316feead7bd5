# Bütepage human-human CSVs: set root (folder with p1/ and p2/) and rate_hz.
# Keys match hsmm_study.data.config.BuetepageHHDatasetConfig.
name: buetepage_hh
root: ???
segmentation: ../shared/data/buetepage_hh/segmentation
rate_hz: ???
downsample: 1
train_fraction: 0.8
relative: true
repair_truncated: true
min_length: 2
