"""sb3-contrib RecurrentPPO checkpoints import as ours, safely, and act exactly as in sb3.

The equality checks run the imported policy in our Baoding env for a whole episode and replay
its observations through an independent float64 forward of sb3-contrib's layout (and through
sb3-contrib's own ``predict`` where the bench extra is installed).
"""

from __future__ import annotations

import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from curriculum_rl.interop.safe_pickle import UnsafePickleError, load_restricted
from curriculum_rl.interop.sb3 import (
    VEC_NORMALIZE_RECORDS,
    Sb3ImportError,
    import_sb3,
    read_policy,
    read_vecnormalize,
)
from tests.helpers import RunsCode, reference_policy_dir


@pytest.fixture(scope="module")
def reference() -> Path:
    return reference_policy_dir()


@pytest.fixture(scope="module")
def imported(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("imported") / "run"
    import_sb3(reference, reference / "env.pkl", out, "baoding", "sds", 0)
    return out


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def sb3_layout_actions(weights: dict, mean: np.ndarray, var: np.ndarray, obs: np.ndarray):
    """sb3-contrib's deterministic actions for one episode's observations, in float64 numpy:
    VecNormalize, then lstm_actor (gates i, f, g, o), policy_net (Linear-ReLU pairs), action_net
    and the clip to the action space."""
    w = {k: v.double().numpy() for k, v in weights.items()}
    hidden = w["lstm_actor.weight_hh_l0"].shape[1]
    h, c = np.zeros(hidden), np.zeros(hidden)
    out = []
    for o in obs.astype(np.float64):
        x = np.clip((o - mean) / np.sqrt(var + 1e-8), -10.0, 10.0).astype(np.float32)
        gates = (
            w["lstm_actor.weight_ih_l0"] @ x
            + w["lstm_actor.bias_ih_l0"]
            + w["lstm_actor.weight_hh_l0"] @ h
            + w["lstm_actor.bias_hh_l0"]
        )
        i, f, g, o_gate = np.split(gates, 4)
        c = _sigmoid(f) * c + _sigmoid(i) * np.tanh(g)
        h = _sigmoid(o_gate) * np.tanh(c)
        z, k = h, 0
        while f"mlp_extractor.policy_net.{k}.weight" in w:
            z = np.maximum(
                w[f"mlp_extractor.policy_net.{k}.weight"] @ z
                + w[f"mlp_extractor.policy_net.{k}.bias"],
                0.0,
            )
            k += 2
        out.append(np.clip(w["action_net.weight"] @ z + w["action_net.bias"], -1.0, 1.0))
    return np.array(out)


def _one_episode(checkpoint: Path, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Observations and clipped actions of one deterministic episode of the imported policy."""
    from curriculum_rl.train.checkpoint import load_checkpoint_context
    from curriculum_rl.train.evaluation import iter_policy_steps

    ctx = load_checkpoint_context(checkpoint)
    _, params = ctx.variant("current")
    env = ctx.make_env(1, params, seed)
    obs, actions = [], []
    try:
        for step in iter_policy_steps(env, ctx.actor, np.ones(1, dtype=np.int64), seed):
            obs.append(step.observation[0].copy())
            actions.append(np.clip(step.policy_action[0], -1.0, 1.0))
    finally:
        env.close()
    return np.array(obs), np.array(actions)


def test_imported_policy_acts_as_the_sb3_layout_over_a_whole_episode(reference, imported):
    obs, actions = _one_episode(imported)
    assert len(obs) > 50  # the balls are held long enough for the LSTM state to matter
    weights = torch.load(reference / "policy.pth", map_location="cpu", weights_only=True)
    vecnorm = load_restricted(reference / "env.pkl", VEC_NORMALIZE_RECORDS)
    expected = sb3_layout_actions(
        weights, vecnorm["obs_rms"]["mean"], vecnorm["obs_rms"]["var"], obs
    )
    np.testing.assert_allclose(actions, expected, atol=1e-5, rtol=0)


def test_imported_policy_acts_as_sb3_contribs_own_predict(reference, imported):
    sb3_contrib = pytest.importorskip(
        "sb3_contrib", reason="sb3-contrib is not installed (pip install 'curriculum-rl[bench]')"
    )
    import gymnasium as gym

    obs, actions = _one_episode(imported)
    policy = sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy(
        gym.spaces.Box(-10.0, 10.0, (86,), np.float32),
        gym.spaces.Box(-1.0, 1.0, (39,), np.float32),
        lambda _: 0.0,
        net_arch=dict(pi=[256, 256], vf=[256, 256]),
        lstm_hidden_size=256,
        activation_fn=torch.nn.ReLU,  # the reference's (policy_kwargs in its data); sb3's is Tanh
        ortho_init=False,
    )
    policy.load_state_dict(
        torch.load(reference / "policy.pth", map_location="cpu", weights_only=True)
    )
    stats = read_vecnormalize(reference / "env.pkl")
    mean, var = stats.obs_mean.numpy(), stats.obs_var.numpy()
    state, start, got = None, np.ones(1, dtype=bool), []
    for o in obs:
        x = np.clip((o - mean) / np.sqrt(var + 1e-8), -10, 10).astype(np.float32)[None]
        action, state = policy.predict(x, state, start, deterministic=True)
        got.append(action[0])
        start = np.zeros(1, dtype=bool)
    np.testing.assert_allclose(actions, np.array(got), atol=1e-5, rtol=0)


def test_architecture_and_statistics_are_read_from_the_files(reference):
    policy = read_policy(reference)
    a = policy.arch
    assert (a.obs_dim, a.action_dim, a.lstm_hidden, a.lstm_layers) == (86, 39, 256, 1)
    assert a.mlp_hidden == (256, 256)
    assert policy.hyperparameters["num_timesteps"] == 8_240_000
    stats = read_vecnormalize(reference / "env.pkl")
    assert stats.obs_mean.shape == (86,) and stats.clip_obs == 10.0 and stats.epsilon == 1e-8
    assert stats.obs_count > 9e6 and stats.norm_reward


def test_a_zip_a_folder_and_a_bare_policy_pth_read_alike(reference, tmp_path):
    archive = tmp_path / "model.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.write(reference / "policy.pth", "policy.pth")
        z.write(reference / "data", "data")
    reads = [read_policy(p) for p in (reference, archive, reference / "policy.pth")]
    for r in reads[1:]:
        assert r.arch == reads[0].arch
        assert all(torch.equal(r.weights[k], reads[0].weights[k]) for k in reads[0].weights)
    assert reads[1].hyperparameters == reads[0].hyperparameters
    assert reads[2].hyperparameters == {}


def test_smaller_architectures_are_read_from_the_weights():
    """The Phase-I model's shape: LSTM 128 for actor and critic, no MLP layers."""
    h, d = 128, 86
    weights = {"log_std": torch.zeros(39)}
    for lstm in ("lstm_actor", "lstm_critic"):
        weights |= {
            f"{lstm}.weight_ih_l0": torch.zeros(4 * h, d),
            f"{lstm}.weight_hh_l0": torch.zeros(4 * h, h),
            f"{lstm}.bias_ih_l0": torch.zeros(4 * h),
            f"{lstm}.bias_hh_l0": torch.zeros(4 * h),
        }
    weights |= {"action_net.weight": torch.zeros(39, h), "action_net.bias": torch.zeros(39)}
    weights |= {"value_net.weight": torch.zeros(1, h), "value_net.bias": torch.zeros(1)}
    from curriculum_rl.interop.sb3 import architecture

    a = architecture(weights)
    assert (a.lstm_hidden, a.mlp_hidden) == (128, ())
    del weights["lstm_critic.weight_ih_l0"]
    with pytest.raises(Sb3ImportError, match="no LSTM of its own"):
        architecture(weights)


def _random_sb3_weights(hidden: int, mlp: tuple[int, ...], obs: int = 86, act: int = 39):
    g = torch.Generator().manual_seed(0)

    def rand(*shape):
        return 0.1 * torch.randn(*shape, generator=g)

    weights = {"log_std": rand(act)}
    for lstm in ("lstm_actor", "lstm_critic"):
        weights |= {
            f"{lstm}.weight_ih_l0": rand(4 * hidden, obs),
            f"{lstm}.weight_hh_l0": rand(4 * hidden, hidden),
            f"{lstm}.bias_ih_l0": rand(4 * hidden),
            f"{lstm}.bias_hh_l0": rand(4 * hidden),
        }
    for net in ("policy_net", "value_net"):
        width = hidden
        for i, w in enumerate(mlp):
            weights[f"mlp_extractor.{net}.{2 * i}.weight"] = rand(w, width)
            weights[f"mlp_extractor.{net}.{2 * i}.bias"] = rand(w)
            width = w
    last = mlp[-1] if mlp else hidden
    weights |= {"action_net.weight": rand(act, last), "action_net.bias": rand(act)}
    weights |= {"value_net.weight": rand(1, last), "value_net.bias": rand(1)}
    return weights


def test_the_phase_1_models_shape_imports_and_acts_as_the_sb3_layout(reference, tmp_path):
    """LSTM 128 without MLP layers (the reference's Phase-I model): config and weights follow."""
    weights = _random_sb3_weights(128, ())
    torch.save(weights, tmp_path / "policy.pth")
    result = import_sb3(tmp_path / "policy.pth", reference / "env.pkl", tmp_path / "run", "baoding")
    assert (result.arch.lstm_hidden, result.arch.mlp_hidden) == (128, ())
    obs, actions = _one_episode(result.checkpoint)
    stats = read_vecnormalize(reference / "env.pkl")
    expected = sb3_layout_actions(weights, stats.obs_mean.numpy(), stats.obs_var.numpy(), obs)
    np.testing.assert_allclose(actions, expected, atol=1e-5, rtol=0)


def test_truncated_and_foreign_files_get_one_clear_error(reference, tmp_path):
    cut = tmp_path / "policy.pth"
    cut.write_bytes((reference / "policy.pth").read_bytes()[:50_000])
    with pytest.raises(Sb3ImportError, match="unreadable"):
        read_policy(cut)
    text = tmp_path / "notes.txt"
    text.write_text("not a model")
    with pytest.raises(Sb3ImportError, match="unreadable"):
        read_policy(text)
    foreign = tmp_path / "foreign.pth"
    torch.save({"weight": torch.zeros(3)}, foreign)
    with pytest.raises(Sb3ImportError, match="not an sb3-contrib RecurrentPPO policy"):
        read_policy(foreign)
    with pytest.raises(Sb3ImportError, match="does not exist"):
        read_policy(tmp_path / "missing.zip")
    short = tmp_path / "env.pkl"
    short.write_bytes((reference / "env.pkl").read_bytes()[:3000])
    with pytest.raises(Sb3ImportError, match="truncated"):
        read_vecnormalize(short)
    other = tmp_path / "other.pkl"
    other.write_bytes(pickle.dumps({"mean": np.zeros(3)}))
    with pytest.raises(Sb3ImportError, match="not an SB3 VecNormalize"):
        read_vecnormalize(other)


def test_a_crafted_pickle_is_refused_without_running(tmp_path):
    marker = tmp_path / "ran"
    evil = tmp_path / "vecnormalize.pkl"
    evil.write_bytes(pickle.dumps({"obs_rms": RunsCode(str(marker))}))
    with pytest.raises(UnsafePickleError, match=r"vecnormalize\.pkl: refusing to load .*system"):
        load_restricted(evil, VEC_NORMALIZE_RECORDS)
    with pytest.raises(Sb3ImportError, match="refusing"):
        read_vecnormalize(evil)
    assert not marker.exists()
    weights = tmp_path / "policy.pth"
    torch.save({"log_std": RunsCode(str(marker))}, weights)
    with pytest.raises(Sb3ImportError, match="refused"):
        read_policy(weights)
    assert not marker.exists()


def test_the_import_command_writes_a_run_that_eval_reads(reference, tmp_path, capsys):
    from curriculum_rl.cli import main

    out = tmp_path / "run"
    main(["import-sb3", str(reference), str(reference / "env.pkl"), "--task", "baoding",
          "--curriculum", "sds", "--stage", "01_hold", "--out", str(out)])  # fmt: skip
    assert "LSTM 256" in capsys.readouterr().out
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[0]["event"] == "import" and events[0]["architecture"]["lstm_hidden"] == 256
    main(["task=baoding", "mode=eval", f"evaluate.checkpoint={out}", "evaluate.episodes=2",
          "evaluate.num_envs=2", f"evaluate.out_dir={tmp_path / 'eval'}"])  # fmt: skip
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["on"] == "01_hold" and summary["metrics"]["episode_length"] > 20
    with pytest.raises(SystemExit) as stop:  # the run directory holds a checkpoint already
        main(["import-sb3", str(reference), "--task", "baoding", "--out", str(out)])
    assert stop.value.code == 2
    assert "already holds checkpoints" in capsys.readouterr().err


def test_import_refuses_a_task_of_another_shape(reference, tmp_path):
    with pytest.raises(Sb3ImportError, match="86 observations to 39 actions"):
        import_sb3(reference, reference / "env.pkl", tmp_path / "r", "hand_pose")
    shutil.rmtree(tmp_path / "r", ignore_errors=True)


def test_the_analysis_records_the_imported_policy(imported, tmp_path):
    from curriculum_rl.analysis.cli import main as analyze

    out = tmp_path / "rollouts.h5"
    analyze(["record", str(imported), "--out", str(out), "--on", "01_hold", "--episodes", "2",
             "--num-envs", "2"])  # fmt: skip
    import h5py

    with h5py.File(out) as f:
        assert len(f.keys()) > 0


# Small Baoding batches, so a resumed imported checkpoint trains a few hundred frames quickly.
_SMALL = (
    "collector.num_envs=4",
    "collector.rollout_length=32",
    "algo.steps_per_env=32",
    "algo.minibatch_size=64",
    "algo.epochs=1",
    "eval.every_frames=0",
    "checkpoint.every_frames=100000",
    "logger.progress=false",
    "logger.plot=false",
)


def test_an_imported_checkpoint_resumes_and_trains(reference, tmp_path):
    from curriculum_rl.train.checkpoint import load_checkpoint
    from curriculum_rl.train.trainer import train
    from tests.helpers import compose

    run = tmp_path / "run"
    import_sb3(reference, reference / "env.pkl", run, "baoding", "sds", 0, _SMALL)
    _, before = load_checkpoint(run)
    cfg = compose(["task=baoding", "curriculum=sds", f"resume={run}", "total_frames=256", *_SMALL])
    result = train(cfg, run)
    assert result.frames == 256 and result.stage == 0
    _, after = load_checkpoint(run)
    moved = after.actor["head.mean.weight"] - before.actor["head.mean.weight"]
    assert 0 < float(moved.abs().max()) < 1e-2  # trained on, from the imported weights
    assert float(after.actor["trunk.obs_norm.count"]) > float(
        before.actor["trunk.obs_norm.count"]
    )  # the imported normaliser's ~9.4M samples keep counting


def test_a_run_starts_from_the_imported_policy_at_a_later_stage(imported, tmp_path):
    from curriculum_rl.train.checkpoint import load_checkpoint
    from curriculum_rl.train.run_dir import load_events
    from curriculum_rl.train.trainer import train
    from tests.helpers import compose

    run = tmp_path / "run"
    cfg = compose(["task=baoding", "curriculum=sds", f"init_from={imported}", "total_frames=256",
                   "curriculum.start_stage=02_speed_30_rp", *_SMALL])  # fmt: skip
    result = train(cfg, run)
    assert (result.frames, result.stage_name) == (256, "02_speed_30_rp")
    event = next(e for e in load_events(run / "events.jsonl") if e["event"] == "init_from")
    assert {"actor", "critic", "observation normaliser"} <= set(event["taken"])
    assert event["architecture"]["lstm_hidden"] == 256
    _, source = load_checkpoint(imported)
    _, after = load_checkpoint(run)
    imported_count = float(source.actor["trunk.obs_norm.count"])
    assert float(after.actor["trunk.obs_norm.count"]) == imported_count + 256
