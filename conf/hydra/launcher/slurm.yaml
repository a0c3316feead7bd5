# A Slurm cluster through submitit: -m hydra/launcher=slurm hydra.launcher.partition=NAME.
# One job per sweep point; each job runs its repeats on the cpus_per_task CPUs Slurm
# allocates it: n_jobs is SLURM_CPUS_PER_TASK in the job (conf/config.yaml and the report's
# run configs, which use 2 outside Slurm; n_jobs=N on the command line wins).
defaults:
  - submitit_slurm

timeout_min: 120
nodes: 1
tasks_per_node: 1
cpus_per_task: 2
mem_gb: 4
array_parallelism: 64
partition: null
setup:
  - export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
