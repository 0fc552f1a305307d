"""The config a resumed run continues with: its saved config plus what the command line says.

A resumed run starts from the config saved in its checkpoint, so a forgotten override cannot
silently change it. Overrides given with ``resume=`` apply on top: a config-group choice (e.g.
``algo=throughput``) replaces that group's values, a ``key=value`` that key. What would break the
run is refused: another task or curriculum, another network shape or observation variant.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf

from curriculum_rl.config.errors import ConfigError

# Groups whose choice selects the run's identity: resuming with another one is refused.
_IDENTITY_GROUPS = {"task": "task.name", "curriculum": "curriculum.name"}
_GROUPS = {"algo", "collector", "eval", "logger", "checkpoint"}
# Keys that only say how to resume, not what the run is.
_NOT_THE_RUN = {"resume", "run_dir"}
# Values a checkpoint's weights fix.
_FIXED = ("algo.lstm_hidden", "algo.lstm_layers", "algo.mlp_hidden", "task.env.observation")


def _flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, Mapping):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def resumed_config(
    given: DictConfig, saved: Mapping[str, Any], overrides: Iterable[str]
) -> tuple[DictConfig, dict[str, tuple[Any, Any]]]:
    """``(config, changes)``: the saved config with the command line's ``overrides`` (as
    ``key=value`` strings; ``given`` is what Hydra composed from them) applied on top, and what
    that changed, ``key -> (saved, now)``."""
    merged = OmegaConf.create(dict(saved))
    given_plain = OmegaConf.to_container(given, resolve=True)
    for item in overrides:
        key = item.split("=", 1)[0].lstrip("+~")
        if key.startswith("hydra") or key in _NOT_THE_RUN:
            continue
        if key in _IDENTITY_GROUPS:
            path = _IDENTITY_GROUPS[key]
            if OmegaConf.select(merged, path) != OmegaConf.select(given, path):
                raise ConfigError(
                    f"{key}={OmegaConf.select(given, path)} on resume, but the run is "
                    f"{key}={OmegaConf.select(merged, path)}: start a new run (or init_from=) "
                    "for another one"
                )
            continue
        if key in _GROUPS:
            merged[key] = given_plain[key]
            continue
        OmegaConf.update(merged, key, OmegaConf.select(given, key), force_add=True)
    before, after = _flatten(dict(saved)), _flatten(OmegaConf.to_container(merged, resolve=True))
    changes = {k: (before.get(k), v) for k, v in after.items() if before.get(k) != v}
    changes.update({k: (v, None) for k, v in before.items() if k not in after})
    for key in _FIXED:
        if key in changes:
            was, now = changes[key]
            raise ConfigError(
                f"{key}={now} on resume, but the run's checkpoint has {key}={was}: that would "
                "break it; start a new run with init_from= instead"
            )
    for key in _NOT_THE_RUN:
        changes.pop(key, None)
        OmegaConf.update(merged, key, OmegaConf.select(given, key), force_add=True)
    return merged, changes


def describe_changes(changes: Mapping[str, tuple[Any, Any]]) -> str:
    """One line: ``algo.lr 2.55673e-05 -> 5e-05, total_frames 409600 -> 819200``."""
    return ", ".join(f"{k} {a} -> {b}" for k, (a, b) in sorted(changes.items()))
