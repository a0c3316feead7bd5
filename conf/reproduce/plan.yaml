# The runs that feed the report. `make reproduce` (`hsmm-study reproduce`) runs every step as
#   hsmm-study experiment=<config> <overrides> <profile overrides> hydra.run.dir=<results>/<name>
# and then rebuilds reports/ from their folders. The settings of each run (dataset, batch
# size, repeats, resampling) live in its experiment config, conf/experiment/<config>.yaml;
# a step adds only what differs from it. The experiment of a step is the last part of its
# config name (report/model_comparison -> model_comparison), a registered experiment
# (hsmm_study.experiments.registry); --repeats applies to the steps whose entry is `repeated`.

# The regularisation ablation: the package's default (reg relative to each dimension's
# training variance) beside absolute reg, and beside the reference implementation's
# protocol (absolute reg at k-bins, reg**2 per M-step).
absolute_reg: &absolute_reg [model.reg_scale=absolute]
reference_reg: &reference_reg [model.reg_scale=absolute, model.reg_schedule=init_then_squared]

steps:
  - {name: hyperparameters, config: report/hyperparameters}
  - {name: model_comparison, config: report/model_comparison}
  - {name: model_comparison_absolute_reg, config: report/model_comparison,
     overrides: ["experiment.approaches=[hsmm]", *absolute_reg]}
  - {name: model_comparison_reference_reg, config: report/model_comparison,
     overrides: ["experiment.approaches=[hsmm]", *reference_reg]}
  - {name: classifier_accuracy, config: report/classifier_accuracy}
  - {name: classifier_accuracy_absolute_reg, config: report/classifier_accuracy,
     overrides: [*absolute_reg]}
  - {name: classifier_accuracy_reference_reg, config: report/classifier_accuracy,
     overrides: [*reference_reg]}
  - {name: noise_test, config: report/noise_test}
  - {name: noise_test_absolute_reg, config: report/noise_test, overrides: [*absolute_reg]}
  - {name: noise_test_reference_reg, config: report/noise_test, overrides: [*reference_reg]}
  - {name: regularisation, config: report/regularisation}
  - {name: model_inspection_handshake, config: report/model_inspection,
     overrides: [experiment.interaction=handshake]}
  - {name: model_inspection_rocket_fist_bump, config: report/model_inspection,
     overrides: [experiment.interaction=rocket_fist_bump]}
  - {name: pepper_trials, config: report/pepper_trials}
  # The human-model ablation: the recorded hand replayed open loop (it never meets the robot).
  - {name: pepper_trials_replay, config: report/pepper_trials, overrides: [sim.human=replay]}
  - {name: study_analysis, config: report/study_analysis}

# Overrides a profile adds to every step. full: the reported reproduction (the settings
# above). quick: to check the pipeline in a few minutes (under 3 on the idle 2-core VM):
# every step on the built-in synthetic data with 10 demonstrations per interaction (not
# 24: 8 train, 2 test) and 3 repeats in one process, the Pepper trials at the natural
# height and the configured distance beside the derived main condition (2 x 2 placements,
# not the full 4 x 4 sweep) with one test demonstration per interaction.
profiles:
  full: []
  quick: [dataset=synthetic, dataset.n_demos_per_interaction=10, repeats=3, n_jobs=1,
          "sim.height_offsets=[0.0]", "sim.distances=[0.85]", sim.max_test_demos=1]
