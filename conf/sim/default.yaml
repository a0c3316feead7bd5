# Pepper trials in pybullet (keys: hsmm_study.experiments.pepper_trials.PepperTrialsConfig).
# The human's body frame (x forward, y left, z up, origin at the right collar) faces Pepper
# with its origin at (distance, lateral, collar_height + height_offset) in Pepper's world.
defaults:
  - pepper_trials_schema
  - _self_

controllers: [hard_coded, hsmm, hsmm_ik]
control_rate_hz: 100.0
physics_rate_hz: 240.0
distance: 0.85
lateral: -0.08
collar_height: 1.45
# lowered to suit Pepper's height, and the natural height
height_offsets: [-0.55, 0.0]
smoothing_s: 0.0
# HSMM+IK: contact states within contact_margin (m) of the model's closest approach; the IK
# runs while the filter's probability of them is at least ik_min_contact_weight
contact_margin: 0.1
ik_min_contact_weight: 0.05
