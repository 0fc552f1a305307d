# Metrics to metrics.csv and TensorBoard (tb/ in the run directory).
backend: tensorboard
