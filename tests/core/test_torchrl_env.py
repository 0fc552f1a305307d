"""The TorchRL adapter: specs, partial resets, recurrent-state zeroing, params versions."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.helpers import require_pointmass


@pytest.fixture
def env():
    require_pointmass()
    from curriculum_rl.envs.torchrl_env import TorchRLBatchedEnv
    from curriculum_rl_pointmass.env import PointMassEnv, PointMassEnvConfig

    config = PointMassEnvConfig(episode_steps=3)
    return TorchRLBatchedEnv(lambda: PointMassEnv(4, config=config), {"h": (1, 2)}, seed=0)


def test_specs_match_the_batched_env(env):
    from torchrl.envs.utils import check_env_specs

    from curriculum_rl.envs.torchrl_env import TorchRLBatchedEnv
    from curriculum_rl_pointmass.env import PointMassEnv

    assert env.batch_size == torch.Size([4])
    assert env.observation_spec["observation"].shape == (4, 6)
    assert env.action_spec.shape == (4, 2)
    # Recurrent-state entries come from the policy, so TorchRL's checker (random actions, no
    # policy) runs on the adapter without them.
    check_env_specs(TorchRLBatchedEnv(lambda: PointMassEnv(4), seed=0))


def test_partial_reset_marks_only_the_reset_envs(env):
    td = env.reset()
    assert td["is_init"].all() and (td["h"] == 0).all()
    td["h"] = torch.ones(4, 1, 2)  # as if the policy had run
    td["is_init"] = torch.zeros(4, 1, dtype=torch.bool)
    td["action"] = torch.zeros(4, 2)
    td["_reset"] = torch.tensor([True, False, True, False]).unsqueeze(-1)
    td["done"] = td["_reset"].clone()
    out = env.reset(td)
    assert out["is_init"].squeeze(-1).tolist() == [True, False, True, False]
    assert out["h"][:, 0, 0].tolist() == [0.0, 1.0, 0.0, 1.0]


def test_params_apply_at_episode_starts_and_are_versioned(env):
    from curriculum_rl_pointmass.env import PointMassParams

    td = env.reset()
    env.set_params(PointMassParams(target_distance=2.0), version=7)
    before = np.linalg.norm(env.batched.target, axis=-1)
    td["action"] = torch.zeros(4, 2)
    td = env.step(td)
    assert (td["next", "params_version"] == 0).all()  # running episodes keep their params
    assert np.allclose(np.linalg.norm(env.batched.target, axis=-1), before)
    mask = torch.tensor([True, True, False, False]).unsqueeze(-1)
    out = env.reset(td["next"].set("_reset", mask))
    assert out["params_version"].tolist() == [7, 7, 0, 0]
    assert np.allclose(np.linalg.norm(env.batched.target[:2], axis=-1), 2.0)


def test_a_collector_carries_recurrent_state_and_resets_it_at_episode_starts():
    require_pointmass()
    from torchrl.collectors import Collector

    from curriculum_rl.build import EnvFactory
    from curriculum_rl.models.normalization import RunningMeanStd
    from curriculum_rl.models.policy import CollectorPolicy
    from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic
    from curriculum_rl.train.collection import _worker_env
    from curriculum_rl_pointmass.env import PointMassEnvConfig, PointMassParams, make_env

    norm = RunningMeanStd(6)
    actor = RecurrentActor(norm, 6, 2, 8, (8,))
    critic = RecurrentCritic(norm, 6, 8, (8,))
    shapes = {k: (1, 8) for k in ("actor_h", "actor_c", "critic_h", "critic_c")}
    factory = EnvFactory(make_env, PointMassParams(), PointMassEnvConfig(episode_steps=5))
    env = _worker_env(factory, 3, 0, shapes, 0)
    collector = Collector(
        env,
        CollectorPolicy(actor, critic),
        frames_per_batch=3 * 12,
        total_frames=-1,
        trust_policy=True,
    )
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.shape == (3, 12)
    starts = batch["is_init"].squeeze(-1)
    assert starts[:, [0, 5, 10]].all() and starts.sum() == 9  # 5-step episodes
    h = batch["actor_h"]
    assert (h[starts] == 0).all() and (h[~starts].abs().sum(-1) > 0).all()
    # the state stored at step t+1 is the one the policy produced at step t
    torch.testing.assert_close(batch["actor_h"][:, 1:4], batch["next", "actor_h"][:, 0:3])
