# @package _global_
# Pepper trials in pybullet; settings in the sim group (conf/sim/default.yaml, keys:
# hsmm_study.experiments.pepper_trials.PepperTrialsConfig), e.g.
# hsmm-study experiment=pepper_trials dataset=nuisi sim.height_offsets=[0.0]
defaults:
  - /experiment/pepper_trials_schema@experiment
