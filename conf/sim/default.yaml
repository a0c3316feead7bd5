# Pepper trials in pybullet (keys: hsmm_study.sim.config.PepperTrialsConfig, validated
# with their allowed ranges before any fit). The human's body frame (x forward, y left, z up,
# origin at the right collar) faces Pepper with its origin at
# (distance, lateral, collar_height + height_offset) in Pepper's world.
defaults:
  - pepper_trials_schema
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
# another Pepper model (docs/simulation.md): urdf: /path/to/pepper.urdf, hand_link: its palm link
urdf: null
hand_link: r_palm
