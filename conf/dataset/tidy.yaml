# Your own recordings in the tidy format (docs/data.md): set path, leader, follower, rate_hz.
# Keys match hsmm_study.data.config.TidyDatasetConfig.
name: tidy
path: ???
leader: ???
follower: []
# columns of the file to skip, e.g. the follower columns for leader-only classification
ignore: []
rate_hz: ???
split_unlabelled: true
train_fraction: 0.8
min_length: 2
# text encoding of a CSV; null: UTF-8 (with or without a byte-order mark), e.g. latin-1
encoding: null
