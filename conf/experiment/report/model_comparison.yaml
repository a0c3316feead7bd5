# @package _global_
# The report's model_comparison run (`make reproduce`, conf/reproduce/plan.yaml): NuiSI, 100 repeats
# (as the paper), each on a random batch of 6 training demonstrations per interaction.
# NuiSI has 7-9 per interaction (the paper drew 15 of its 24-56): a batch of 15 would
# take all of them in every repeat and make the repeats identical.
defaults:
  - /schema/experiment/model_comparison@experiment
  - override /dataset: nuisi

repeats: 100
n_jobs: ${oc.decode:${oc.env:SLURM_CPUS_PER_TASK,2}}  # 2 here, the allocated CPUs in a Slurm job
experiment:
  batch_size: 6
