"""sb3-contrib ``RecurrentPPO`` checkpoints (and their ``VecNormalize``) as curriculum-rl's.

What is read, and how:

* the model: the ``.zip`` that ``RecurrentPPO.save`` writes, its unzipped folder, or a bare
  ``policy.pth``. Only ``policy.pth`` (a tensor state dict, read with ``weights_only=True``) and
  the plain JSON fields of ``data`` are used; ``data``'s base64 cloudpickles are never decoded.
  The architecture is read from the weights: actor LSTM and separate critic LSTM (sizes,
  layers), the MLPs after them (``net_arch`` pi / vf), the action head and the
  state-independent ``log_std``. The weights do not say the MLPs' activation: ``data``'s
  ``policy_kwargs`` must name ReLU (the reference's; SB3's default is Tanh, which is refused);
  a bare ``policy.pth`` is assumed to use ReLU.
* the ``VecNormalize`` pickle: read with :func:`~curriculum_rl.interop.safe_pickle.load_restricted`
  (numpy arrays and plain containers only): observation and return statistics, clips, epsilon.

sb3-contrib's layout maps one to one onto ours (:func:`to_state_dicts`): ``lstm_actor`` /
``lstm_critic`` -> ``trunk.lstm``, ``mlp_extractor.policy_net`` / ``value_net`` -> ``trunk.mlp``,
``action_net`` -> ``head.mean``, ``log_std`` -> ``head.log_std``, ``value_net`` -> ``value``, and
``VecNormalize.obs_rms`` -> the observation normaliser shared by actor and critic. sb3's
deterministic action is ``action_net``'s mean clipped to the action space, which is our
deterministic policy followed by the env's own clip to ``[-1, 1]``.

:func:`import_sb3` writes a run directory with one checkpoint (frames 0, at a chosen stage of a
chosen curriculum) that ``mode=eval``, ``curriculum-rl-analyze``, ``resume=`` and ``init_from=``
read like any other. Adam's moments are not imported (a continued run starts them fresh).
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch

from curriculum_rl.interop.safe_pickle import Record, UnsafePickleError, load_restricted

_VEC_NORMALIZE = "stable_baselines3.common.vec_env.vec_normalize.VecNormalize"
_RUNNING_MEAN_STD = "stable_baselines3.common.running_mean_std.RunningMeanStd"
# Classes a VecNormalize pickle holds besides numpy arrays: read as plain records.
VEC_NORMALIZE_RECORDS = (
    _VEC_NORMALIZE,
    _RUNNING_MEAN_STD,
    "gym.spaces.box.Box",
    "gymnasium.spaces.box.Box",
    "gym.spaces.dict.Dict",
    "gymnasium.spaces.dict.Dict",
    "numpy.random._pickle.__randomstate_ctor",
    "numpy.random._pickle.__generator_ctor",
    "numpy.random._pickle.__bit_generator_ctor",
)
# Hyperparameters worth keeping from ``data`` (plain JSON numbers there).
_DATA_FIELDS = (
    "n_envs",
    "num_timesteps",
    "learning_rate",
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "normalize_advantage",
    "use_sde",
)
_MLP_KEY = re.compile(r"^mlp_extractor\.(policy_net|value_net)\.(\d+)\.weight$")


class Sb3ImportError(ValueError):
    """An sb3 file is missing, unreadable, unsafe or of an architecture we do not cover."""


@dataclass(frozen=True)
class Sb3Architecture:
    """What an sb3-contrib recurrent policy's weights say about its networks."""

    obs_dim: int
    action_dim: int
    lstm_hidden: int
    lstm_layers: int
    mlp_hidden: tuple[int, ...]


@dataclass
class Sb3Policy:
    """A read sb3-contrib ``RecurrentPPO`` policy.

    Attributes:
        weights: the policy's state dict (sb3 names).
        arch: its architecture.
        hyperparameters: plain fields of ``data`` (empty for a bare ``policy.pth``).
        source: the file or folder it came from.
    """

    weights: dict[str, torch.Tensor]
    arch: Sb3Architecture
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    source: str = ""


@dataclass
class VecNormalizeStats:
    """Observation and return statistics of an SB3 ``VecNormalize`` (float64 arrays)."""

    obs_mean: torch.Tensor
    obs_var: torch.Tensor
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float
    clip_obs: float
    clip_reward: float
    gamma: float
    epsilon: float
    norm_obs: bool
    norm_reward: bool


# ------------------------------------------------------------------------------------ reading


def read_policy(path: str | Path) -> Sb3Policy:
    """Read an sb3-contrib ``RecurrentPPO`` model: ``.zip``, unzipped folder or ``policy.pth``."""
    path = Path(path).expanduser()
    if not path.exists():
        raise Sb3ImportError(f"{path} does not exist")
    data: dict[str, Any] = {}
    if path.is_dir():
        weights_file = path / "policy.pth"
        if not weights_file.is_file():
            raise Sb3ImportError(f"{path} has no policy.pth (expected an unzipped sb3 model)")
        weights = _load_weights(weights_file.read_bytes(), weights_file)
        if (path / "data").is_file():
            data = _read_data((path / "data").read_bytes(), path / "data")
    elif zipfile.is_zipfile(path) and not _is_torch_zip(path):
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "policy.pth" not in names:
                raise Sb3ImportError(f"{path} is a zip without policy.pth: not an sb3 model")
            weights = _load_weights(archive.read("policy.pth"), path)
            if "data" in names:
                data = _read_data(archive.read("data"), path)
    else:
        weights = _load_weights(path.read_bytes(), path)
    arch = architecture(weights, path)
    _check_data(data, path)
    hyper = {k: data[k] for k in _DATA_FIELDS if isinstance(data.get(k), (int, float, bool))}
    return Sb3Policy(weights, arch, hyper, str(path))


def _is_torch_zip(path: Path) -> bool:
    """A bare ``policy.pth`` is itself a zip (torch's format) holding ``*/data.pkl``."""
    with zipfile.ZipFile(path) as archive:
        return any(n.endswith("data.pkl") for n in archive.namelist())


def _load_weights(raw: bytes, source: Path) -> dict[str, torch.Tensor]:
    from curriculum_rl.train.checkpoint import CheckpointError, safe_torch_load

    try:
        state = safe_torch_load(io.BytesIO(raw), source)
    except CheckpointError as exc:
        raise Sb3ImportError(f"the policy weights were refused: {exc}") from None
    except pickle.UnpicklingError:
        raise Sb3ImportError(
            f"{source}: the policy weights are unreadable (not a torch state dict, or truncated)"
        ) from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError) as exc:
        raise Sb3ImportError(
            f"{source}: the policy weights are unreadable ({type(exc).__name__}); the file may "
            "be truncated"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise Sb3ImportError(f"{source}: the policy weights are not a state dict of tensors")
    return dict(state)


def _read_data(raw: bytes, source: Path) -> dict[str, Any]:
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise Sb3ImportError(f"{source}: its sb3 'data' is not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise Sb3ImportError(f"{source}: its sb3 'data' is not a JSON object")
    return data


def _check_data(data: dict[str, Any], source: Path) -> None:
    """What ``data`` says that the weights cannot: the activation and gSDE."""
    kwargs = data.get("policy_kwargs")
    activation = kwargs.get("activation_fn") if isinstance(kwargs, dict) else None
    if isinstance(activation, str) and "ReLU" not in activation:
        raise Sb3ImportError(
            f"{source}: activation {activation} is not covered (curriculum-rl's MLPs use ReLU)"
        )
    if data.get("use_sde") is True:
        raise Sb3ImportError(f"{source}: gSDE policies (use_sde=True) are not covered")


def architecture(weights: dict[str, torch.Tensor], source: Path | str = "") -> Sb3Architecture:
    """The architecture the weights of a ``RecurrentActorCriticPolicy`` describe (or a clear
    error where it is one our networks do not cover)."""
    where = f"{source}: " if source else ""
    for key in ("lstm_actor.weight_ih_l0", "action_net.weight", "log_std", "value_net.weight"):
        if key not in weights:
            raise Sb3ImportError(
                f"{where}no {key!r} in the weights: not an sb3-contrib RecurrentPPO policy"
            )
    if "lstm_critic.weight_ih_l0" not in weights:
        raise Sb3ImportError(
            f"{where}the critic has no LSTM of its own (shared_lstm or enable_critic_lstm=False); "
            "curriculum-rl's critic is a separate LSTM"
        )
    if weights["log_std"].dim() != 1:
        raise Sb3ImportError(f"{where}log_std is not a vector (gSDE policies are not covered)")
    extra = [k for k in weights if k.startswith(("features_extractor.", "pi_features", "vf_feat"))]
    if extra:
        raise Sb3ImportError(f"{where}a features extractor with weights is not covered: {extra}")

    def lstm_shape(prefix: str) -> tuple[int, int, int]:
        layers = sum(1 for k in weights if re.fullmatch(rf"{prefix}\.weight_ih_l\d+", k))
        w = weights[f"{prefix}.weight_ih_l0"]
        return int(w.shape[1]), int(w.shape[0]) // 4, layers

    obs_dim, hidden, layers = lstm_shape("lstm_actor")
    if lstm_shape("lstm_critic") != (obs_dim, hidden, layers):
        raise Sb3ImportError(
            f"{where}actor LSTM {lstm_shape('lstm_actor')} and critic LSTM "
            f"{lstm_shape('lstm_critic')} (input, hidden, layers) differ; curriculum-rl's "
            "networks share one shape"
        )
    mlps: dict[str, list[int]] = {"policy_net": [], "value_net": []}
    for key in weights:
        match = _MLP_KEY.match(key)
        if match:
            mlps[match.group(1)].append(int(match.group(2)))
    widths = {}
    for net, indices in mlps.items():
        indices.sort()
        if indices != list(range(0, 2 * len(indices), 2)):
            raise Sb3ImportError(f"{where}mlp_extractor.{net} is not Linear/ReLU pairs")
        widths[net] = tuple(
            int(weights[f"mlp_extractor.{net}.{i}.weight"].shape[0]) for i in indices
        )
    if widths["policy_net"] != widths["value_net"]:
        raise Sb3ImportError(
            f"{where}net_arch pi {list(widths['policy_net'])} and vf {list(widths['value_net'])} "
            "differ; curriculum-rl's actor and critic MLPs share one shape"
        )
    return Sb3Architecture(
        obs_dim=obs_dim,
        action_dim=int(weights["action_net.weight"].shape[0]),
        lstm_hidden=hidden,
        lstm_layers=layers,
        mlp_hidden=widths["policy_net"],
    )


def read_vecnormalize(path: str | Path) -> VecNormalizeStats:
    """Read an SB3 ``VecNormalize`` pickle without importing SB3 or running anything in it."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise Sb3ImportError(f"VecNormalize file {path} does not exist")
    try:
        obj = load_restricted(path, VEC_NORMALIZE_RECORDS)
    except UnsafePickleError as exc:
        raise Sb3ImportError(str(exc)) from None
    except (ValueError, OSError) as exc:
        raise Sb3ImportError(str(exc)) from None
    if not isinstance(obj, Record) or obj.class_name != _VEC_NORMALIZE:
        kind = obj.class_name if isinstance(obj, Record) else type(obj).__name__
        raise Sb3ImportError(f"{path} holds a {kind}, not an SB3 VecNormalize")
    try:
        obs, ret = obj["obs_rms"], obj["ret_rms"]
        stats = VecNormalizeStats(
            obs_mean=torch.as_tensor(obs["mean"], dtype=torch.float64).reshape(-1),
            obs_var=torch.as_tensor(obs["var"], dtype=torch.float64).reshape(-1),
            obs_count=float(obs["count"]),
            ret_mean=float(ret["mean"]),
            ret_var=float(ret["var"]),
            ret_count=float(ret["count"]),
            clip_obs=float(obj["clip_obs"]),
            clip_reward=float(obj["clip_reward"]),
            gamma=float(obj["gamma"]),
            epsilon=float(obj["epsilon"]),
            norm_obs=bool(obj["norm_obs"]),
            norm_reward=bool(obj["norm_reward"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise Sb3ImportError(
            f"{path}: VecNormalize without the expected statistics ({type(exc).__name__}: {exc}; "
            "dict observation spaces are not covered)"
        ) from None
    if stats.obs_mean.shape != stats.obs_var.shape:
        raise Sb3ImportError(f"{path}: obs_rms mean and var differ in shape")
    return stats


# --------------------------------------------------------------------------------- conversion


def to_state_dicts(
    policy: Sb3Policy, norm: VecNormalizeStats | None
) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """Actor and critic state dicts in curriculum-rl's layout (see the module docstring)."""
    w = {k: v.detach().float().clone() for k, v in policy.weights.items()}
    arch = policy.arch
    obs_norm = _normaliser_state(arch.obs_dim, norm)
    actor: dict[str, torch.Tensor] = {f"trunk.obs_norm.{k}": v for k, v in obs_norm.items()}
    critic = {k: v.clone() for k, v in actor.items()}
    for ours, theirs in ((actor, "lstm_actor"), (critic, "lstm_critic")):
        for k in range(arch.lstm_layers):
            for kind in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
                ours[f"trunk.lstm.{kind}_l{k}"] = w[f"{theirs}.{kind}_l{k}"]
    for ours, net in ((actor, "policy_net"), (critic, "value_net")):
        for i in range(len(arch.mlp_hidden)):
            for kind in ("weight", "bias"):
                ours[f"trunk.mlp.{2 * i}.{kind}"] = w[f"mlp_extractor.{net}.{2 * i}.{kind}"]
    actor["head.mean.weight"] = w["action_net.weight"]
    actor["head.mean.bias"] = w["action_net.bias"]
    actor["head.log_std"] = w["log_std"]
    critic["value.weight"] = w["value_net.weight"]
    critic["value.bias"] = w["value_net.bias"]
    return actor, critic


def _normaliser_state(obs_dim: int, norm: VecNormalizeStats | None) -> dict[str, torch.Tensor]:
    """``RunningMeanStd`` buffers: VecNormalize's ``obs_rms``, or identity without one."""
    if norm is None or not norm.norm_obs:
        mean = torch.zeros(obs_dim, dtype=torch.float64)
        var = torch.ones(obs_dim, dtype=torch.float64)
        count, eps = 1e-4, 1e-8
    else:
        if norm.obs_mean.shape[0] != obs_dim:
            raise Sb3ImportError(
                f"the VecNormalize has {norm.obs_mean.shape[0]} observation features, the policy "
                f"takes {obs_dim}: they are not from the same run"
            )
        mean, var, count, eps = norm.obs_mean, norm.obs_var, norm.obs_count, norm.epsilon
    return {
        "mean": mean.clone(),
        "var": var.clone(),
        "count": torch.tensor(float(count), dtype=torch.float64),
        "shift": mean.float(),
        "scale": (var + eps).rsqrt().float(),
    }


# ------------------------------------------------------------------------------------ import


@dataclass(frozen=True)
class ImportResult:
    """Where :func:`import_sb3` wrote the run and what it read."""

    run_dir: Path
    checkpoint: Path
    arch: Sb3Architecture
    hyperparameters: dict[str, Any]


def import_sb3(
    model: str | Path,
    vecnormalize: str | Path | None,
    out_dir: str | Path,
    task: str,
    curriculum: str = "default",
    stage: str | int = 0,
    overrides: tuple[str, ...] = (),
) -> ImportResult:
    """Turn an sb3-contrib ``RecurrentPPO`` model (+ ``VecNormalize``) into a run directory of ours.

    Args:
        model: ``.zip``, unzipped folder or ``policy.pth``.
        vecnormalize: the run's ``VecNormalize`` pickle (``None``: identity normalisation).
        out_dir: the run directory to write (``checkpoints/ckpt_000000000000.pt``, ``config.yaml``,
            ``events.jsonl``, ``timeline.csv``); must not hold a checkpoint yet.
        task: the task the policy acts in (its observation size must match).
        curriculum: the curriculum the checkpoint belongs to.
        stage: the stage (name or index) it sits at.
        overrides: further config overrides (``key=value``) for the saved config.
    """
    from omegaconf import OmegaConf

    from curriculum_rl.models.normalization import RewardScaler
    from curriculum_rl.models.recurrent import build_networks
    from curriculum_rl.registry import load_task
    from curriculum_rl.run_objects import build_curriculum, resolve_env_config
    from curriculum_rl.train.checkpoint import (
        TrainingState,
        checkpoint_path,
        library_versions,
        list_checkpoints,
        rng_state,
        save_checkpoint,
    )
    from curriculum_rl.train.ppo import PPO
    from curriculum_rl.train.run_dir import RunDir

    policy = read_policy(model)
    norm = read_vecnormalize(vecnormalize) if vecnormalize is not None else None
    arch = policy.arch
    cfg = compose_config(
        [
            f"task={task}",
            f"curriculum={curriculum}",
            f"algo.lstm_hidden={arch.lstm_hidden}",
            f"algo.lstm_layers={arch.lstm_layers}",
            f"algo.mlp_hidden=[{','.join(str(w) for w in arch.mlp_hidden)}]",
            *_normalisation_overrides(norm),
            *overrides,
        ]
    )
    plugin = load_task(cfg.task.name)
    env_config = resolve_env_config(plugin, cfg.task.get("env"))
    cur = build_curriculum(plugin, cfg.curriculum, env_config)
    try:
        index = cur.stage_index(stage)
    except ValueError as exc:
        raise Sb3ImportError(str(exc)) from None
    probe = plugin.make_env(1, cur.stages[index].params, env_config, 0)
    obs_dim, act_dim = probe.observation_size, probe.action_size
    probe.close()
    if (obs_dim, act_dim) != (arch.obs_dim, arch.action_dim):
        raise Sb3ImportError(
            f"{policy.source} maps {arch.obs_dim} observations to {arch.action_dim} actions; task "
            f"{plugin.name!r} (with this config) has {obs_dim} -> {act_dim}"
        )
    actor, critic = build_networks(cfg, obs_dim, act_dim)
    actor_state, critic_state = to_state_dicts(policy, norm)
    actor.load_state_dict(actor_state)
    critic.load_state_dict(critic_state)
    cur.start_at(index)
    base_algo = OmegaConf.to_container(cfg.algo, resolve=True)
    ppo = PPO(actor, critic, cur.algo_settings(base_algo))
    scaler = RewardScaler(
        int(cfg.collector.num_envs), float(cfg.algo.gamma), float(cfg.algo.reward_clip)
    )
    if norm is not None and norm.norm_reward:
        scaler.stats.mean.fill_(norm.ret_mean)
        scaler.stats.var.fill_(norm.ret_var)
        scaler.stats.count.fill_(norm.ret_count)
        scaler.stats._refresh()

    run = RunDir(out_dir)
    if list_checkpoints(run.checkpoints):
        raise Sb3ImportError(f"{run.root} already holds checkpoints; import into a new directory")
    origin = {
        "format": "sb3-contrib RecurrentPPO",
        "model": str(Path(model).expanduser().resolve()),
        "vecnormalize": str(Path(vecnormalize).expanduser().resolve()) if vecnormalize else None,
        "architecture": {**asdict(arch), "mlp_hidden": list(arch.mlp_hidden)},
        "hyperparameters": policy.hyperparameters,
    }
    state = TrainingState(
        task=plugin.name,
        obs_dim=obs_dim,
        act_dim=act_dim,
        config=OmegaConf.to_container(cfg, resolve=True),
        actor=actor.state_dict(),
        critic=critic.state_dict(),
        optimizer=ppo.state_dict(),
        reward_scaler=scaler.state_dict(),
        curriculum=cur.state_dict(),
        rng=rng_state(),
        versions=library_versions(),
        origin=origin,
    )
    path = save_checkpoint(checkpoint_path(run.checkpoints, 0), state)
    run.config.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    run.write_timeline(cur.timeline)
    run.event("import", checkpoint=str(path), stage=index, **origin)
    return ImportResult(run.root, path, arch, policy.hyperparameters)


def _normalisation_overrides(norm: VecNormalizeStats | None) -> list[str]:
    if norm is None:
        return ["algo.normalize_observations=false", "algo.normalize_rewards=false"]
    if not math.isclose(norm.epsilon, 1e-8):
        raise Sb3ImportError(
            f"VecNormalize epsilon {norm.epsilon} is not covered (curriculum-rl uses 1e-8)"
        )
    return [
        f"algo.normalize_observations={str(norm.norm_obs).lower()}",
        f"algo.normalize_rewards={str(norm.norm_reward).lower()}",
        f"algo.obs_clip={norm.clip_obs}",
        f"algo.reward_clip={norm.clip_reward}",
        f"algo.gamma={norm.gamma}",
    ]


def compose_config(overrides: list[str]) -> Any:
    """The run config the ``curriculum-rl`` command would build from these overrides (keys
    checked, values validated)."""
    from curriculum_rl.config.overrides import check_override_keys
    from curriculum_rl.config.precheck import precheck

    check_override_keys(overrides)
    return precheck(overrides)[0]
