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

    from curriculum_rl.models.normalization import RunningMeanStd
    from curriculum_rl.models.policy import CollectorPolicy
    from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic
    from curriculum_rl.run_objects import EnvFactory
    from curriculum_rl.train.collection import _worker_env
    from curriculum_rl_pointmass.env import PointMassEnv, PointMassEnvConfig, PointMassParams

    norm = RunningMeanStd(6)
    actor = RecurrentActor(norm, 6, 2, 8, (8,))
    critic = RecurrentCritic(norm, 6, 8, (8,))
    shapes = {k: (1, 8) for k in ("actor_h", "actor_c", "critic_h", "critic_c")}
    factory = EnvFactory(PointMassEnv, PointMassParams(), PointMassEnvConfig(episode_steps=5))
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


def test_make_vec_steps_the_batched_env_with_next_step_autoreset():
    """gymnasium.make_vec(id, num_envs=N) is the batched env itself behind the VectorEnv API:
    the same observations and rewards as stepping the batched env, and the step after an
    episode ends returns that env's reset observation with reward 0 (its action ignored)."""
    import gymnasium as gym

    import curriculum_rl_tasks.baoding  # noqa: F401  (registers the ids)
    from curriculum_rl.gym_ids import make_gym_vector_env

    vec = gym.make_vec(
        "curriculum_rl/BaodingP1-v0", num_envs=4, vectorization_mode="vector_entry_point"
    )
    ref = make_gym_vector_env("baoding", "P1", num_envs=4).batched
    try:
        obs, _ = vec.reset(seed=3)
        ref.seed(3)
        np.testing.assert_array_equal(obs, ref.reset())
        rng = np.random.default_rng(0)
        ended_before = np.zeros(4, dtype=bool)
        seen_end = seen_restart = False
        for _ in range(60):
            actions = rng.uniform(-1, 1, (4, 39)).astype(np.float32)
            obs, reward, terminated, truncated, info = vec.step(actions)
            expected = ref.step(actions)
            ended = expected.terminated | expected.truncated
            running = ~ended_before
            np.testing.assert_array_equal(obs[running], expected.observation[running])
            np.testing.assert_allclose(reward[running], expected.reward[running], rtol=1e-6)
            if ended_before.any():  # these restarted now
                np.testing.assert_array_equal(
                    obs[ended_before], ref.reset(ended_before)[ended_before]
                )
                assert not reward[ended_before].any() and not terminated[ended_before].any()
                seen_restart = True
            new_ends = ended & running
            if new_ends.any():
                assert (info["_episode"] == new_ends).all()
                np.testing.assert_allclose(
                    info["episode"]["l"][new_ends], expected.episode["episode_length"][new_ends]
                )
                seen_end = True
            ended_before = new_ends
        assert seen_end and seen_restart
    finally:
        vec.close()
        ref.close()
