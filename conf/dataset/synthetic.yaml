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
rest_seconds: 0.1   # at rest before the motion starts (0.8 before 2026-12; NuiSI starts moving at once)
