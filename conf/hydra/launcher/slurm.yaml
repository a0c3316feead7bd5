# A Slurm cluster through submitit: -m hydra/launcher=slurm hydra.launcher.partition=NAME.
# One job per sweep point; each job parallelises its repeats over cpus_per_task (n_jobs).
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
