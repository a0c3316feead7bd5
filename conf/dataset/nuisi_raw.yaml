# One raw NuiSI session (two Nuitrack text files) cut into segments.
# Keys match hsmm_study.data.config.NuisiRawDatasetConfig.
name: nuisi_raw
root: ../shared/data/nuisi/raw
interaction: rocket_fist_bump
leader_file: Rocket_p1.txt
follower_file: Rocket_p2.txt
# [start, stop) frames of each demonstration (the rocket session's published segments)
segments: [[110, 310], [340, 550], [570, 750], [770, 920], [940, 1120], [1140, 1300], [1310, 1470], [1500, 1640], [1680, 1815], [1840, 2000], [2030, 2240], [2290, 2500]]
train_fraction: 0.8
rate_hz: 29.4
repair_truncated: true
filter_glitches: false
max_jump: 0.2
min_length: 2
