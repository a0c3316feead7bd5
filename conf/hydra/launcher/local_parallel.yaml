# Local parallel jobs with joblib (processes). Use with -m hydra/launcher=local_parallel.
# Set n_jobs=1 for the runs (the default) so jobs x repeats does not oversubscribe cores.
defaults:
  - joblib

n_jobs: 2
prefer: processes
