"""Shared builders for the analysis tests: small synthetic rollout datasets with known structure."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from curriculum_rl.analysis.dataset import RolloutDataset, RolloutWriter


@pytest.fixture
def write_dataset(tmp_path: Path) -> Iterator[Callable[..., RolloutDataset]]:
    """``write_dataset(episodes, name=..., **writer_kwargs)`` -> an open :class:`RolloutDataset`.

    ``episodes`` is a list of ``(step_fields, episode_fields)`` pairs.
    """
    opened: list[RolloutDataset] = []

    def make(episodes, name: str = "rollouts.h5", **kwargs) -> RolloutDataset:
        path = tmp_path / name
        with RolloutWriter(path, task="synthetic", seed=1, **kwargs) as writer:
            for steps, fields in episodes:
                writer.append_episode(steps, fields)
        ds = RolloutDataset(path)
        opened.append(ds)
        return ds

    yield make
    for ds in opened:
        ds.close()


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory) -> Path:
    """A pointmass checkpoint after 800 frames of training (small LSTM/MLP; ~3 s)."""
    import torch

    from curriculum_rl.train.trainer import train
    from tests.helpers import TINY, compose, require_pointmass

    require_pointmass()
    torch.set_num_threads(1)
    run_dir = tmp_path_factory.mktemp("tiny_run")
    cfg = compose(
        [
            "task=pointmass",
            *TINY,
            "total_frames=800",
            "eval.every_frames=800",
            "checkpoint.every_frames=800",
            "algo.lstm_hidden=16",
            "algo.mlp_hidden=[16,16]",
            f"run_dir={run_dir}",
        ]
    )
    train(cfg, run_dir)
    return run_dir


@pytest.fixture(scope="session")
def tiny_recording(tiny_checkpoint, tmp_path_factory) -> Path:
    """10 episodes (5 near, 5 far) of the tiny checkpoint, 3 envs in lockstep."""
    from curriculum_rl.analysis.recorder import record_rollouts

    path = tmp_path_factory.mktemp("tiny_rec") / "rollouts.h5"
    record_rollouts(tiny_checkpoint, path, on="near,far", episodes=5, num_envs=3, seed=0)
    return path
