"""Every choice and number of a run config checked before any work, one line per problem.

The schema types a value (Hydra rejects ``algo.epochs=ten``); this module checks what types
cannot: the allowed choices of string fields (``mode``, ``logger.backend``, ...), the ranges of
numbers (frame counts and sizes > 0, probabilities in [0, 1], ``gamma`` in (0, 1], ...), how
values fit together (envs split evenly over workers) and the torch ``device``. Each failure is a
:class:`~curriculum_rl.config.errors.ConfigError` naming the key, the value and what is allowed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.schema import RECURRENT_CORES
from curriculum_rl.curriculum.transition import HANDOFFS

ADVANTAGE_NORMS = ("minibatch", "sequence")
CHOICES: dict[str, tuple[str, ...]] = {
    "mode": ("train", "show", "eval"),
    "logger.backend": ("csv", "tensorboard", "wandb", "mlflow"),
    "curriculum.after_last": ("continue", "stop"),
    "curriculum.handoff": HANDOFFS,
    "algo.advantage_norm": ADVANTAGE_NORMS,
    "algo.recurrent_core": RECURRENT_CORES,
}


@dataclass(frozen=True)
class Range:
    """An allowed numeric range: ``low``/``high`` bounds, each open or closed."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def holds(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below and (not self.integer or float(value).is_integer())

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.high == math.inf:
            return f"{kind} {'>' if self.low_open else '>='} {self.low:g}"
        left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"{kind} in {left}{self.low:g}, {self.high:g}{right}"


POSITIVE_INT = Range(1, integer=True)
COUNT = Range(0, integer=True)
POSITIVE = Range(0, low_open=True)
NON_NEGATIVE = Range(0)
DISCOUNT = Range(0, 1, low_open=True)

RANGES: dict[str, Range] = {
    "total_frames": POSITIVE_INT,
    "seed": COUNT,
    "algo.lr": POSITIVE,
    "algo.target_kl": POSITIVE,
    "algo.lr_min": POSITIVE,
    "algo.adam_eps": POSITIVE,
    "algo.gamma": DISCOUNT,
    "algo.gae_lambda": DISCOUNT,
    "algo.clip_epsilon": POSITIVE,
    "algo.entropy_coeff": NON_NEGATIVE,
    # TorchRL's ClipPPOLoss drops the critic's term at 0 (and PPO then cannot build it).
    "algo.critic_coeff": POSITIVE,
    "algo.max_grad_norm": POSITIVE,
    "algo.epochs": POSITIVE_INT,
    "algo.steps_per_env": POSITIVE_INT,
    "algo.minibatch_size": POSITIVE_INT,
    "algo.sequence_length": POSITIVE_INT,
    "algo.obs_clip": POSITIVE,
    "algo.reward_clip": POSITIVE,
    "algo.lstm_hidden": POSITIVE_INT,
    "algo.lstm_layers": POSITIVE_INT,
    "algo.update_threads": Range(1, 2, integer=True),
    "collector.num_envs": POSITIVE_INT,
    "collector.workers": POSITIVE_INT,
    "collector.rollout_length": POSITIVE_INT,
    "collector.torch_threads": POSITIVE_INT,
    "eval.every_frames": COUNT,
    "eval.episodes": POSITIVE_INT,
    "eval.num_envs": POSITIVE_INT,
    "eval.seed": COUNT,
    "checkpoint.every_frames": POSITIVE_INT,
    "checkpoint.keep_last": COUNT,
    "evaluate.episodes": POSITIVE_INT,
    "evaluate.num_envs": POSITIVE_INT,
    "evaluate.seed": COUNT,
}

_DEVICE = re.compile(r"^(cpu|cuda|cuda:\d+)$")


def _get(cfg: Any, key: str) -> Any:
    node = cfg
    for part in key.split("."):
        node = node.get(part) if hasattr(node, "get") else None
        if node is None:
            return None
    return node


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def check_device(device: str, cuda_count: Callable[[], int] | None = None) -> None:
    """``cpu``, ``cuda`` or ``cuda:N`` of a CUDA device that is present."""
    if not _DEVICE.match(str(device)):
        raise ConfigError(f"device={device!r}; choices: cpu, cuda, cuda:N")
    if str(device) == "cpu":
        return
    if cuda_count is None:
        import torch

        def cuda_count() -> int:
            return torch.cuda.device_count() if torch.cuda.is_available() else 0

    present = cuda_count()
    index = int(str(device).partition(":")[2] or 0)
    if index >= present:
        where = f"{present} CUDA device(s) present" if present else "no CUDA device is available"
        raise ConfigError(f"device={device!r}, but {where}; use device=cpu")


def validate_config(cfg: Any) -> None:
    """Check choices, ranges, their fit and the device; raise :class:`ConfigError` on the first
    problem, naming the key, the value and what is allowed."""
    for key, choices in CHOICES.items():
        value = _get(cfg, key)
        if value is not None and str(value) not in choices:
            raise ConfigError(f"{key}={value!r}; choices: {', '.join(choices)}")
    for key, allowed in RANGES.items():
        value = _get(cfg, key)
        if value is None:
            continue
        number = _number(value)
        if number is None or not allowed.holds(number):
            raise ConfigError(f"{key}={value!r} is out of range: must be {allowed.describe()}")
    for width in _get(cfg, "algo.mlp_hidden") or ():
        if _number(width) is None or not POSITIVE_INT.holds(float(width)):
            raise ConfigError(
                f"algo.mlp_hidden={list(_get(cfg, 'algo.mlp_hidden'))}: every width must be an "
                "integer >= 1 ([] for no MLP layers)"
            )
    lr, lr_min = _get(cfg, "algo.lr"), _get(cfg, "algo.lr_min")
    if _get(cfg, "algo.target_kl") and lr is not None and lr_min is not None and lr_min > lr:
        raise ConfigError(
            f"algo.lr_min={lr_min} is above algo.lr={lr}: with algo.target_kl the rate adapts "
            "within [lr_min, lr]"
        )
    envs, workers = _get(cfg, "collector.num_envs"), _get(cfg, "collector.workers")
    if envs is not None and workers is not None and int(envs) % int(workers):
        raise ConfigError(
            f"collector.num_envs={envs} does not split evenly over collector.workers={workers}: "
            "use a num_envs that is a multiple of workers"
        )
    check_device(str(_get(cfg, "device") or "cpu"))
