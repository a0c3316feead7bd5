# @package _global_
# The report's classifier run (`make reproduce`, conf/reproduce/plan.yaml): NuiSI, 100
# repeats on random batches of 6 training demonstrations per interaction (see
# report/model_comparison.yaml), every demonstration resampled to 250 steps as the
# reference did.
defaults:
  - /schema/experiment/classifier_accuracy@experiment
  - override /dataset: nuisi

repeats: 100
n_jobs: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,2}}  # 2 here, the allocated CPUs in a Slurm job
experiment:
  batch_size: 6
features:
  n_steps: 250
