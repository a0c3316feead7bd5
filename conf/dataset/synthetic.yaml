# Built-in synthetic interactions (the default; no download needed).
# Keys match hsmm_study.data.config.SyntheticDatasetConfig.
name: synthetic
n_demos_per_interaction: 24
interactions:
- hand_wave
- handshake
- rocket_fist_bump
- parachute_fist_bump
rate_hz: 30.0
noise_std: 0.005
max_lag_frames: 5
train_fraction: 0.8
seed: 0
min_length: 2
