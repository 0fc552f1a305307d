"""W&B and MLflow beside metrics.csv, in their offline modes (skipped where not installed)."""

from __future__ import annotations

import pytest

from curriculum_rl.train.run_dir import read_metrics
from curriculum_rl.train.trainer import train
from tests.helpers import TINY, compose, require_pointmass


def test_wandb_offline_keeps_the_run_beside_metrics_csv(tmp_path, monkeypatch):
    pytest.importorskip(
        "wandb", reason="wandb is not installed (pip install 'curriculum-rl[wandb]')"
    )
    require_pointmass()
    monkeypatch.setenv("WANDB_SILENT", "true")
    run = tmp_path / "run"
    train(compose(["task=pointmass", *TINY, "total_frames=800", "logger=wandb",
                   "logger.offline=true"]), run)  # fmt: skip
    runs = list((run / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and list(runs[0].glob("*.wandb"))
    assert "train/episodes" in read_metrics(run / "metrics.csv")  # still the source of truth


def test_mlflow_logs_every_metric_to_a_local_store(tmp_path):
    pytest.importorskip(
        "mlflow", reason="mlflow is not installed (pip install 'curriculum-rl[mlflow]')"
    )
    require_pointmass()
    import mlflow

    run = tmp_path / "run"
    train(compose(["task=pointmass", *TINY, "total_frames=800", "logger=mlflow"]), run)
    mlflow.set_tracking_uri(f"sqlite:///{run / 'mlflow.db'}")
    (found,) = mlflow.search_runs(experiment_names=["curriculum-rl"], output_format="list")
    assert "train/episodes" in found.data.metrics
    history = mlflow.MlflowClient().get_metric_history(found.info.run_id, "train/episodes")
    assert [m.step for m in history] == [
        f for f, _ in read_metrics(run / "metrics.csv")["train/episodes"]
    ]
