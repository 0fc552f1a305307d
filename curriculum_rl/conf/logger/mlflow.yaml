# Metrics to metrics.csv and MLflow (logger.tracking_uri, default sqlite:///<run dir>/mlflow.db).
backend: mlflow
