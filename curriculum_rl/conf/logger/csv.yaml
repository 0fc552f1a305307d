# Metrics to metrics.csv only.
backend: csv
