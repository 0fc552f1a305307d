"""Checkpoints: everything needed to continue a run exactly, written atomically.

:class:`TrainingState` is the one checkpoint schema: what the trainer writes, what ``resume=``,
``init_from=``, ``mode=eval``, the analysis and the sb3 import read. On disk it is one
``torch.save`` file holding a plain dict (:meth:`TrainingState.to_payload`):

============== =========================================================================
key            content
============== =========================================================================
format         ``CHECKPOINT_FORMAT`` (bumped on incompatible changes)
actor          actor ``state_dict`` (includes the observation-normaliser statistics)
critic         critic ``state_dict``
optimizer      Adam ``state_dict``
reward_scaler  reward-scaling statistics
curriculum     ``Curriculum.state_dict()`` (stage, criterion state, timeline)
stage_best     the current stage's best evaluated learner state (actor, critic, optimizer,
               reward scaler, frame, metric value) for the next stage's hand-off, or None
counters       global frames, frames in the current stage, iterations, last eval/ckpt frames
rng            torch, numpy and Python RNG states
config         the resolved run config (plain dict)
task           task name, observation and action sizes
versions       Python, library and package versions and the git commit that wrote it
origin         (imported checkpoints only) where the weights came from, architecture
============== =========================================================================

Checkpoints are shared between users, so they are read with ``torch.load(weights_only=True)``
and an explicit allowlist (:data:`CHECKPOINT_GLOBALS`): tensors, plain containers and numbers,
and the numpy pieces of numpy's RNG state. Anything else a file names -- a class to import, a
callable -- is refused before it is built, so a crafted checkpoint cannot run code on load.
"""

from __future__ import annotations

import os
import pickle
import random
import re
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import torch
from omegaconf import OmegaConf

from curriculum_rl.curriculum.curriculum import Curriculum
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic, build_networks
from curriculum_rl.registry import TaskPlugin, load_task
from curriculum_rl.run_objects import build_curriculum, resolve_env_config, resolve_variant

CHECKPOINT_FORMAT = 1
_NAME = re.compile(r"ckpt_(\d+)\.pt$")
_GLOBAL = re.compile(r"GLOBAL ([\w.]+)")


def _numpy_rng_globals() -> list[Any]:
    """What pickles of numpy's RNG state (``np.random.get_state()``) reference: arrays, their
    dtypes and the array constructor, under numpy 1's and numpy 2's module names."""
    multiarray = np._core.multiarray if hasattr(np, "_core") else np.core.multiarray
    reconstruct = multiarray._reconstruct
    return [
        np.ndarray,
        np.dtype,
        type(np.dtype(np.uint32)),
        (reconstruct, "numpy.core.multiarray._reconstruct"),
        (reconstruct, "numpy._core.multiarray._reconstruct"),
    ]


# Everything a checkpoint may hold beyond torch's own weights-only set (tensors, plain
# containers, numbers, strings).
CHECKPOINT_GLOBALS: list[Any] = _numpy_rng_globals()


class CheckpointError(RuntimeError):
    """A checkpoint is missing, unreadable or from an incompatible run."""


@dataclass
class Counters:
    """Frame and iteration counters."""

    frames: int = 0
    frames_in_stage: int = 0
    iterations: int = 0
    last_eval_frame: int = 0
    last_ckpt_frame: int = 0
    # Seconds of training up to the checkpoint, summed over resumes (metrics' wall_time_s axis).
    wall_time_s: float = 0.0


@dataclass
class TrainingState:
    """What a checkpoint holds (the only checkpoint schema; see the module docstring).

    State dicts stay plain data (tensors, numbers, containers) so that checkpoints load with
    ``weights_only=True``.
    """

    task: str
    obs_dim: int
    act_dim: int
    config: dict[str, Any]
    actor: dict[str, Any]
    critic: dict[str, Any]
    optimizer: dict[str, Any]
    reward_scaler: dict[str, Any] | None
    curriculum: dict[str, Any]
    counters: Counters = field(default_factory=Counters)
    rng: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, Any] | None = None
    stage_best: dict[str, Any] | None = None
    origin: dict[str, Any] | None = None

    @property
    def stage_name(self) -> str:
        """The name of the stage the run was on."""
        return str(self.curriculum["stage_names"][int(self.curriculum["index"])])

    def to_payload(self) -> dict[str, Any]:
        """The dict written to disk."""
        payload = {
            "format": CHECKPOINT_FORMAT,
            "actor": self.actor,
            "critic": self.critic,
            "optimizer": self.optimizer,
            "reward_scaler": self.reward_scaler,
            "curriculum": self.curriculum,
            "stage_best": self.stage_best,
            "counters": asdict(self.counters),
            "rng": self.rng,
            "config": self.config,
            "task": {"name": self.task, "obs_dim": self.obs_dim, "act_dim": self.act_dim},
            "versions": self.versions,
        }
        if self.origin is not None:
            payload["origin"] = self.origin
        return payload

    @classmethod
    def from_payload(cls, payload: dict[str, Any], path: Path) -> TrainingState:
        """Read :meth:`to_payload`'s dict; :class:`CheckpointError` if it is not one."""
        if not isinstance(payload, dict) or "format" not in payload:
            raise CheckpointError(f"{path} is not a curriculum-rl checkpoint")
        if payload["format"] != CHECKPOINT_FORMAT:
            raise CheckpointError(
                f"checkpoint {path} has format {payload['format']}, this version reads "
                f"{CHECKPOINT_FORMAT}"
            )
        required = {"actor", "critic", "optimizer", "curriculum", "counters", "config", "task"}
        missing = required - set(payload)
        if missing:
            raise CheckpointError(f"checkpoint {path} lacks {sorted(missing)}")
        task = payload["task"]
        # Checkpoints written before the action size was saved: the policy head's size.
        act_dim = task.get("act_dim", payload["actor"]["head.mean.bias"].shape[0])
        known = set(Counters.__dataclass_fields__)
        return cls(
            task=str(task["name"]),
            obs_dim=int(task["obs_dim"]),
            act_dim=int(act_dim),
            config=payload["config"],
            actor=payload["actor"],
            critic=payload["critic"],
            optimizer=payload["optimizer"],
            reward_scaler=payload.get("reward_scaler"),
            curriculum=payload["curriculum"],
            counters=Counters(**{k: v for k, v in payload["counters"].items() if k in known}),
            rng=payload.get("rng") or {},
            versions=payload.get("versions"),
            stage_best=payload.get("stage_best"),
            origin=payload.get("origin"),
        )


def rng_state() -> dict[str, Any]:
    """The global RNG states (torch, CUDA where initialised, numpy, Python)."""
    state = {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore :func:`rng_state` (a CUDA state only where CUDA is available)."""
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if state.get("cuda") is not None and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


_VERSIONED = (
    "curriculum-rl",
    "torch",
    "torchrl",
    "tensordict",
    "mujoco",
    "myo-sim",
    "gymnasium",
    "numpy",
    "hydra-core",
)


def library_versions() -> dict[str, str | None]:
    """Python's and the libraries' versions, and the git commit of this package's checkout
    (``None`` outside one): what a resumed run is compared against."""
    import platform
    import subprocess
    from importlib import metadata

    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    try:
        done = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
        out["git_commit"] = done.stdout.strip() if done.returncode == 0 else None
    except (OSError, subprocess.TimeoutExpired):
        out["git_commit"] = None
    return out


def version_changes(saved: dict[str, Any] | None, now: dict[str, Any]) -> dict[str, list[Any]]:
    """``{name: [saved, now]}`` for every version that differs (nothing for old checkpoints)."""
    if not saved:
        return {}
    return {k: [saved.get(k), v] for k, v in now.items() if saved.get(k) != v}


def save_checkpoint(path: Path, state: TrainingState) -> Path:
    """Write ``state`` to ``path`` atomically (temporary file, fsync, rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        torch.save(state.to_payload(), f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def checkpoint_path(directory: Path, frames: int) -> Path:
    """The file name of the checkpoint at ``frames``."""
    return directory / f"ckpt_{frames:012d}.pt"


def list_checkpoints(directory: Path) -> list[Path]:
    """Checkpoints in ``directory``, oldest first."""
    if not directory.is_dir():
        return []
    found = [p for p in directory.iterdir() if _NAME.search(p.name)]
    return sorted(found, key=lambda p: int(_NAME.search(p.name).group(1)))


def resolve_checkpoint(target: str | os.PathLike[str]) -> Path:
    """A checkpoint file from a file path or a run directory (its latest checkpoint)."""
    path = Path(target).expanduser()
    if path.is_dir():
        candidates = list_checkpoints(path / "checkpoints") or list_checkpoints(path)
        if not candidates:
            raise CheckpointError(
                f"no checkpoint found in {path} (looked for checkpoints/ckpt_*.pt); "
                "pass a checkpoint file or a run directory that has written one"
            )
        return candidates[-1]
    if not path.exists():
        raise CheckpointError(f"checkpoint {path} does not exist")
    return path


def run_dir_of(target: str | os.PathLike[str]) -> Path | None:
    """The run directory whose ``checkpoints/`` holds the checkpoint ``target`` names (a file
    or a run directory, as :func:`resolve_checkpoint` reads it); ``None`` for a loose file."""
    path = resolve_checkpoint(target)
    return path.parent.parent if path.parent.name == "checkpoints" else None


def safe_torch_load(file: Path | BinaryIO, name: str | Path | None = None) -> Any:
    """``torch.load`` restricted to :data:`CHECKPOINT_GLOBALS` (see the module docstring).

    ``file`` is a path or a binary stream (``name`` then says where it came from). Raises
    :class:`CheckpointError` naming the file and what it tried to build when the file
    references anything outside the allowlist; nothing it names is imported or called.
    """
    try:
        with torch.serialization.safe_globals(CHECKPOINT_GLOBALS):
            return torch.load(file, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = _GLOBAL.search(str(exc))
        if found is None:
            raise
        raise CheckpointError(
            f"{name or file} refers to {found.group(1)}, which a checkpoint may not hold (only "
            "tensors, numpy RNG state and plain containers are loaded); nothing in it was run. "
            "Load only checkpoints from sources you trust"
        ) from None


def load_checkpoint(target: str | os.PathLike[str]) -> tuple[Path, TrainingState]:
    """Read a checkpoint (a file, or a run directory's newest); a missing, truncated, foreign
    or unsafe file raises :class:`CheckpointError`."""
    path = resolve_checkpoint(target)
    try:
        payload = safe_torch_load(path)
    except CheckpointError:
        raise
    except (EOFError, RuntimeError, pickle.UnpicklingError, zipfile.BadZipFile, OSError) as exc:
        raise CheckpointError(
            f"checkpoint {path} is unreadable ({type(exc).__name__}: {exc}); it may be truncated "
            "or corrupt — resume from an earlier checkpoint in the same directory"
        ) from exc
    return path, TrainingState.from_payload(payload, path)


def load_newest_readable(directory: Path) -> tuple[Path, TrainingState, list[str]]:
    """The newest checkpoint in ``directory`` that loads, and why each newer one did not (a
    requeued job must continue after a crash that left a truncated file behind)."""
    skipped: list[str] = []
    for path in reversed(list_checkpoints(directory)):
        try:
            return (*load_checkpoint(path), skipped)
        except CheckpointError as exc:
            skipped.append(str(exc))
    raise CheckpointError(
        f"no readable checkpoint in {directory}: " + "; ".join(skipped or ["none written"])
    )


def prune_checkpoints(directory: Path, keep_last: int, keep: set[Path]) -> None:
    """Delete all but the newest ``keep_last`` checkpoints, never those in ``keep``."""
    periodic = [p for p in list_checkpoints(directory) if p not in keep]
    for old in periodic[: max(0, len(periodic) - keep_last)]:
        old.unlink(missing_ok=True)


def load_policy(checkpoint: str | Path) -> tuple[Path, TrainingState, Any, Any]:
    """The actor (and critic) of a checkpoint, rebuilt from the config saved in it (eval mode)."""
    path, state = load_checkpoint(checkpoint)
    saved = OmegaConf.create(state.config)
    actor, critic = build_networks(saved, state.obs_dim, state.act_dim)
    actor.load_state_dict(state.actor)
    critic.load_state_dict(state.critic)
    actor.eval()
    critic.eval()
    return path, state, actor, critic


@dataclass
class CheckpointContext:
    """A checkpoint with what it takes to run its policy on its task again.

    Attributes:
        path: the checkpoint file.
        state: its contents (``state.config`` is the run's resolved config).
        actor, critic: the rebuilt networks (eval mode).
        plugin: the task plugin the run trained on.
        env_config: the run's env config (``task.env`` applied).
        curriculum: the run's curriculum, restored to the checkpoint's state.
    """

    path: Path
    state: TrainingState
    actor: RecurrentActor
    critic: RecurrentCritic
    plugin: TaskPlugin
    env_config: Any
    curriculum: Curriculum

    @property
    def task(self) -> str:
        return self.state.task

    def variant(self, on: str) -> tuple[str, Any]:
        """``(label, params)`` of a variant, stage name or index, ``current`` or ``last``."""
        return resolve_variant(self.plugin, self.curriculum, str(on))

    def make_env(self, num_envs: int, params: Any, seed: int) -> Any:
        """A fresh env of the task with the run's env config."""
        return self.plugin.make_env(int(num_envs), params, self.env_config, int(seed))


def load_checkpoint_context(checkpoint: str | Path) -> CheckpointContext:
    """Load a checkpoint (file or run directory) with its policy, task, env config, curriculum."""
    path, state, actor, critic = load_policy(checkpoint)
    saved = OmegaConf.create(state.config)
    plugin = load_task(saved.task.name)
    env_config = resolve_env_config(plugin, saved.task.get("env"))
    curriculum = build_curriculum(plugin, saved.curriculum, env_config)
    curriculum.load_state_dict(state.curriculum)
    return CheckpointContext(path, state, actor, critic, plugin, env_config, curriculum)
