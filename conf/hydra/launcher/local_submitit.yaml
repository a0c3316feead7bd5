# submitit's local executor: the Slurm code path (pickled jobs, submitit folders) run on
# this machine, for trying a cluster sweep before submitting it. Its jobs get no
# SLURM_CPUS_PER_TASK, so their n_jobs stays 1, the cpus_per_task below.
defaults:
  - submitit_local

timeout_min: 60
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 2
