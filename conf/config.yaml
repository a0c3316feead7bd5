# hsmm-study: the top-level config. Schemas: hsmm_study/config.py (a misspelt key fails).
# `_self_` first, so the groups (experiment files are `# @package _global_`) can change the
# top-level keys below; `config_schema` adds the types (its seed/repeats/n_jobs are MISSING,
# so the values here stay).
defaults:
  - _self_
  - config_schema
  - dataset: synthetic
  - model: hsmm
  - experiment: headline
  - optional study: default
  - optional sim: default
  - override hydra/launcher: basic   # local_parallel | local_submitit | slurm (conf/hydra/launcher)

seed: 0        # every random draw of a run derives from this (np.random.SeedSequence)
repeats: 3     # repeats on random training batches (100 in the paper)
# processes for the repeats inside one run (-1: every CPU this process may use); in a
# Slurm job (hydra/launcher=slurm) the CPUs allocated to it (cpus_per_task), else 1
n_jobs: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,1}}

hydra:
  callbacks:
    sweep_progress:   # a progress bar over a multirun's jobs on stderr (when a terminal)
      _target_: hsmm_study.cli.SweepProgress
  job:
    name: hsmm-study   # the log file name (hsmm-study --help is built from conf/)
    chdir: false
    config:
      override_dirname:
        # n_jobs changes speed, not results: a sweep re-run with other n_jobs resumes
        exclude_keys: [n_jobs, hydra.launcher.n_jobs]
  run:
    dir: outputs/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    # Fix this (hydra.sweep.dir=multirun/NAME) to resume a sweep: each job's folder is
    # named by its overrides, so a re-run finds the jobs that already completed.
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
