# Metrics to metrics.csv and Weights & Biases (logger.offline=true keeps the run in <run dir>/wandb).
backend: wandb
