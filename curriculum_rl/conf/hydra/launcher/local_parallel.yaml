# Multirun jobs in parallel processes on one machine (hydra-joblib-launcher).
# Each job is a whole training run: size n_jobs x (collector workers + physics threads) to the
# machine's cores, e.g. on 2 cores: hydra.launcher.n_jobs=2 task.env.physics_threads=1.
defaults:
  - joblib
n_jobs: 2
