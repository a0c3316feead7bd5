# Pepper trials in pybullet (keys: hsmm_study.sim.config.PepperTrialsConfig, validated
# with their allowed ranges before any fit). The human's body frame (x forward, y left, z up,
# origin at the right collar) faces Pepper with its origin at
# (distance, lateral, collar_height + height_offset) in Pepper's world.
defaults:
  - /schema/sim/pepper_trials@_here_
  - _self_

controllers: [hard_coded, hsmm, hsmm_ik]
control_rate_hz: 100.0
physics_rate_hz: 240.0
# the main condition: derived from the training demos' contact phases and Pepper's reach
# (hsmm_study.sim.reach.derive_main_placement; NuiSI: offset -0.45 m at 0.75 m) and added to
# the sweep; main_placement=configured: the natural height (offset 0) at `distance`
main_placement: reach
reach_tolerance: 0.02
distance: 0.85
lateral: -0.08
collar_height: 1.45
# the placement sweep around it: every height offset x every distance (m), the derived main
# condition's added; offset 0 (the natural height) and 1.0 m are out of Pepper's reach
height_offsets: [0.0, -0.25, -0.6]
distances: [0.6, 0.85, 1.0]
smoothing_s: 0.0
# HSMM+IK: contact states within contact_margin (m) of the model's closest approach; the IK
# runs while the filter's probability of them is at least ik_min_contact_weight
contact_margin: 0.1
ik_min_contact_weight: 0.05
# the human (docs/simulation.md "The human"): responsive moves the replayed hand, in the
# contact phase of handshake and fist bumps, towards a meeting point human_gain of the way to
# Pepper's palm (reaction delay human_delay_s, minimum-jerk ramp human_ramp_s, at most
# human_max_correction m); replay: the open-loop ablation
human: responsive
human_gain: 0.5
human_delay_s: 0.2
human_ramp_s: 0.3
human_max_correction: 0.15
# sensing the human: the controller sees the tracker frame this many recorded frames late;
# Gaussian noise sigma (m) per axis on every tracked joint (0: off; the recordings already
# carry their tracker's noise), seeded by noise_seed and the demonstration
tracking_latency_frames: 1
tracking_noise_m: 0.0
noise_seed: 0
# another Pepper model (docs/simulation.md): urdf: /path/to/pepper.urdf, hand_link: its palm
# link, a link after the right wrist (RWristYaw); the model's right-arm joint frames must be
# within 1 mm of the package's kinematic chain
urdf: null
hand_link: r_palm
