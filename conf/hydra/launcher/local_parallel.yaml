# Local parallel jobs with joblib (processes). Use with -m hydra/launcher=local_parallel.
# Each job is allocated one CPU: keep the runs' n_jobs=1 (the default) so jobs x repeats
# does not oversubscribe cores.
defaults:
  - joblib

n_jobs: 2
prefer: processes
