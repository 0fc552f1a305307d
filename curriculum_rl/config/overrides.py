"""Command-line overrides before Hydra composes them: unknown keys refused with the valid ones
named, and the plugin-typed subtrees opened for keys the presets do not list."""

from __future__ import annotations

import dataclasses
import difflib
import typing

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.schema import Config

_GROUPS = {"task", "curriculum", "algo", "collector", "eval", "logger", "checkpoint"}
# Subtrees whose keys are validated later against the plugin's own types.
_FREE = {
    ("task", "env"),
    ("curriculum", "params"),
    ("curriculum", "params_for"),
    ("curriculum", "stages"),
}


def _nested_schema(cls: type, name: str) -> type | None:
    hint = typing.get_type_hints(cls).get(name)
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


def check_override_keys(overrides: list[str]) -> None:
    """Fail fast on override keys the schema does not have, naming the valid ones."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except Exception as exc:
        raise ConfigError(f"cannot parse overrides {overrides}: {exc}") from exc
    for override in parsed:
        key = override.key_or_group
        if key.startswith("hydra") or override.package is not None:
            continue
        parts = key.split(".")
        if len(parts) == 1 and parts[0] in _GROUPS | {"task_curriculum"}:
            continue  # a config-group choice: Hydra checks it and lists the options
        cls: type | None = Config
        for depth, part in enumerate(parts):
            if tuple(parts[:depth]) in _FREE or cls is None:
                break
            fields = [f.name for f in dataclasses.fields(cls)]
            if part not in fields:
                where = ".".join(parts[:depth]) or "the top level"
                close = difflib.get_close_matches(part, fields, n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise ConfigError(
                    f"unknown config key '{key}'{hint}; keys of {where}: {', '.join(fields)}"
                )
            cls = _nested_schema(cls, part)


def open_subtrees(overrides: list[str]) -> list[str]:
    """Let ``task.env.*``, ``curriculum.params.*`` and ``curriculum.params_for.*`` set keys the
    presets do not list.

    Those subtrees are typed by the task plugin, not by the core schema; their keys are
    checked against the plugin's own types when the run is built (naming the valid keys), so
    the command line needs no ``+``/``++`` prefixes for them.
    """
    out = []
    for item in overrides:
        key = item.split("=", 1)[0]
        if "=" in item and key.startswith(
            ("task.env.", "curriculum.params.", "curriculum.params_for.")
        ):
            item = "++" + item
        out.append(item)
    return out
