# @package _global_
# Pepper trials in pybullet; settings in the sim group (conf/sim/default.yaml, keys:
# hsmm_study.sim.config.PepperTrialsConfig), e.g.
# hsmm-study experiment=pepper_trials dataset=nuisi sim.height_offsets=[0.0]
defaults:
  - /schema/experiment/pepper_trials@experiment
