"""The rollout recorder on a tiny trained pointmass checkpoint: fields, shapes, episode counts,
alignment with the evaluation loop, and the per-layer recomputation of the policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from curriculum_rl.analysis.activations import layer_names, policy_layers
from curriculum_rl.analysis.dataset import RolloutDataset
from curriculum_rl.analysis.presets import BUILTIN_PRESETS, Preset, PresetError, resolve_preset
from curriculum_rl.analysis.recorder import checkpoint_context, record_rollouts
from curriculum_rl.models.normalization import RunningMeanStd
from curriculum_rl.models.recurrent import RecurrentActor
from curriculum_rl.train.evaluation import episode_quotas, run_episodes

STEP_FIELDS = {
    "observation": (6,),
    "action": (2,),
    "reward": (),
    "lstm_h": (16,),
    "lstm_c": (16,),
    "lstm_out": (16,),
    "layer_1": (16,),
    "layer_2": (16,),
    "qpos": (2,),
    "qvel": (2,),
    "ctrl": (2,),
    "reward/distance": (),
    "reward/solved": (),
}


def test_recording_has_every_field_with_its_shape_and_the_exact_episode_count(tiny_recording):
    with RolloutDataset(tiny_recording) as ds:
        assert ds.n_episodes == 10
        assert set(ds.step_fields) == set(STEP_FIELDS)
        for name, shape in STEP_FIELDS.items():
            assert ds.shape(name) == shape, name
        assert (ds.episode_lengths == 40).all() and ds.n_steps == 400
        assert {
            "variant",
            "env_index",
            "terminated",
            "episode_return",
            "episode_length",
            "unstable",
            "solved_fraction",
            "final_distance",
            "target_distance",
            "target_angle",
            "target_x",
            "target_y",
            "success_radius",
        } <= set(ds.episode_fields)
        variants = ds.episode_field("variant")
        assert list(variants) == ["near"] * 5 + ["far"] * 5
        np.testing.assert_allclose(ds.episode_field("target_distance"), [0.5] * 5 + [1.0] * 5)
        attrs = ds.attrs
        assert attrs["task"] == "pointmass" and attrs["recordable"] is True
        assert attrs["control_dt"] == pytest.approx(0.05)
        assert attrs["step_record_fields"] == [
            "qpos",
            "qvel",
            "ctrl",
            "reward/distance",
            "reward/solved",
        ]
        assert attrs["layers"] == ["lstm_h", "lstm_c", "lstm_out", "layer_1", "layer_2"]
        assert [p["episodes"] for p in attrs["parts"]] == [5, 5]
        # reward terms add up; the env's post-step position is the next step's observation
        terms = ds.field("reward/distance") + ds.field("reward/solved")
        np.testing.assert_allclose(terms, ds.field("reward"), atol=1e-5)
        for ep in ds.iter_episodes(["observation", "qpos"]):
            np.testing.assert_allclose(ep["qpos"][:-1], ep["observation"][1:, :2], atol=1e-6)


def test_recorded_episodes_are_the_evaluation_loops_episodes(tiny_checkpoint, tiny_recording):
    ctx = checkpoint_context(tiny_checkpoint)
    with RolloutDataset(tiny_recording) as ds:
        for part, variant in enumerate(["near", "far"]):
            _, params = ctx.variant(variant)
            env = ctx.make_env(3, params, 0)
            env.set_params(params)
            stats = run_episodes(env, ctx.actor, 5, part, exact=True)
            sel = ds.select(variant=variant)
            for key in ("episode_return", "final_distance", "solved_fraction"):
                np.testing.assert_array_equal(
                    np.sort(ds.episode_field(key, sel)), np.sort(stats[key])
                )


def test_recorded_layers_replay_to_the_policys_actions(tiny_checkpoint, tiny_recording):
    actor = checkpoint_context(tiny_checkpoint).actor
    fields = ["observation", "action", "lstm_h", "lstm_c", "layer_2"]
    with RolloutDataset(tiny_recording) as ds, torch.no_grad():
        for ep in ds.iter_episodes(fields, [0, 7]):
            h = torch.zeros(1, *actor.trunk.state_shape)
            c = torch.zeros_like(h)
            for t, obs in enumerate(ep["observation"]):
                is_init = torch.tensor([[t == 0]])
                loc, _, h, c = actor.step(torch.from_numpy(obs[None]), h, c, is_init)
                # one env here, three when recorded: BLAS may round differently (1 ulp)
                close = {"rtol": 1e-5, "atol": 1e-6}
                np.testing.assert_allclose(loc.numpy()[0], ep["action"][t], **close)
                np.testing.assert_allclose(h.reshape(-1).numpy(), ep["lstm_h"][t], **close)
                np.testing.assert_allclose(c.reshape(-1).numpy(), ep["lstm_c"][t], **close)
            last = actor.head.mean(torch.from_numpy(ep["layer_2"]))
            np.testing.assert_allclose(last.numpy(), ep["action"], atol=1e-6)


def test_policy_layers_equal_actor_step_for_a_two_layer_lstm():
    torch.manual_seed(0)
    norm = RunningMeanStd(5)
    norm.update(torch.randn(64, 5) * 3 + 1)
    actor = RecurrentActor(norm, 5, 3, lstm_hidden=8, mlp_hidden=(6, 4, 7), lstm_layers=2)
    assert layer_names(actor) == ["lstm_h", "lstm_c", "lstm_out", "layer_1", "layer_2", "layer_3"]
    h = torch.randn(4, 2, 8)
    c = torch.randn(4, 2, 8)
    with torch.no_grad():
        for t in range(5):
            obs = torch.randn(4, 5)
            is_init = torch.tensor([[t == 0], [False], [t == 3], [True]])
            loc, _, h1, c1 = actor.step(obs, h, c, is_init)
            loc2, h2, c2, layers = policy_layers(actor, obs, h, c, is_init)
            assert torch.equal(loc, loc2) and torch.equal(h1, h2) and torch.equal(c1, c2)
            assert layers["lstm_h"].shape == (4, 16) and layers["layer_3"].shape == (4, 7)
            assert torch.equal(layers["lstm_out"], h1[:, -1])
            assert (layers["layer_1"] >= 0).all()  # after the ReLU
            h, c = h1, c1


def test_episode_quotas():
    assert list(episode_quotas(10, 4)) == [3, 3, 3, 3]
    assert list(episode_quotas(10, 4, exact=True)) == [3, 3, 2, 2]
    assert list(episode_quotas(2, 4, exact=True)) == [1, 1, 0, 0]


def test_presets_resolve_for_the_task_and_explain_what_is_missing(tiny_checkpoint, monkeypatch):
    ctx = checkpoint_context(tiny_checkpoint)
    assert resolve_preset(ctx.plugin, "near_far").parts == (("near", 50), ("far", 50))
    with pytest.raises(PresetError, match="it is a preset of task 'baoding'.*presets: near_far"):
        resolve_preset(ctx.plugin, "baoding_sv")
    monkeypatch.setitem(BUILTIN_PRESETS, "pointmass", {"sv": Preset("sv", (("SV_cw", 5),))})
    with pytest.raises(PresetError, match=r"needs variant\(s\) \['SV_cw'\].*variants: far, near"):
        resolve_preset(ctx.plugin, "sv", ctx.curriculum)
    # a stage name resolves like evaluate.on does
    assert resolve_preset(ctx.plugin, "near_far", ctx.curriculum).episodes == 100


def test_recording_a_preset_with_fewer_episodes(tiny_checkpoint, tmp_path):
    result = record_rollouts(
        tiny_checkpoint, tmp_path / "p.h5", preset="near_far", episodes=2, num_envs=4
    )
    assert result.n_episodes == 4 and result.preset.parts == (("near", 2), ("far", 2))
    assert set(result.metrics) == {"near", "far"}
    with pytest.raises(FileExistsError):
        record_rollouts(tiny_checkpoint, tmp_path / "p.h5", on="far", episodes=1)
