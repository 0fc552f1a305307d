"""Named rollout recordings: lists of ``(variant, episodes)`` recorded into one dataset.

A preset is looked up for the checkpoint's task, in this order:

1. the plugin's own ``TaskPlugin.recording_presets`` (``{name: ((variant, episodes), ...)}``);
2. :data:`BUILTIN_PRESETS`, keyed by task name: the paper's Baoding datasets, so the Baoding
   plugin only has to provide the variants (``SV_cw``, ``SV_ccw``, ``LV``).

Every variant a preset names must be one of the plugin's ``variants`` (a stage name, a stage
index, ``current`` or ``last`` also resolve, as in ``curriculum-rl mode=eval evaluate.on=...``).
Part ``i`` of a preset is recorded with seed ``seed + i``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


class PresetError(ValueError):
    """An unknown preset, or one the task cannot provide (the message lists what exists)."""


@dataclass(frozen=True)
class Preset:
    """``parts``: ``(variant, episodes)`` pairs recorded, in order, into one dataset."""

    name: str
    parts: tuple[tuple[str, int], ...]
    description: str = ""

    @property
    def episodes(self) -> int:
        return sum(n for _, n in self.parts)

    def with_episodes(self, episodes: int | None) -> Preset:
        """The same variants with ``episodes`` each (``None``: unchanged)."""
        if episodes is None:
            return self
        return Preset(self.name, tuple((v, int(episodes)) for v, _ in self.parts), self.description)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "parts": [list(p) for p in self.parts]}


BUILTIN_PRESETS: dict[str, dict[str, Preset]] = {
    "baoding": {
        "baoding_sv": Preset(
            "baoding_sv",
            (("SV_cw", 500), ("SV_ccw", 500)),
            "Baoding-SV: small variations (ball size U(0.020, 0.022) m, mass U(0.14, 0.16) kg), "
            "500 clockwise + 500 counter-clockwise episodes",
        ),
        "baoding_lv": Preset(
            "baoding_lv", (("LV", 1000),), "Baoding-LV: 1,000 episodes of the Phase II variations"
        ),
    },
}


def _as_preset(name: str, value: Preset | Sequence[tuple[str, int]]) -> Preset:
    if isinstance(value, Preset):
        return value
    parts = tuple((str(v), int(n)) for v, n in value)
    if not parts or any(n < 1 for _, n in parts):
        raise PresetError(f"preset {name!r}: needs (variant, episodes >= 1) pairs, got {value!r}")
    return Preset(name, parts)


def presets_for(plugin: Any) -> dict[str, Preset]:
    """The presets available for a task plugin (its own first, then the built-in ones)."""
    found = {k: _as_preset(k, v) for k, v in BUILTIN_PRESETS.get(plugin.name, {}).items()}
    own = getattr(plugin, "recording_presets", None) or {}
    found.update({k: _as_preset(k, v) for k, v in own.items()})
    return found


def resolve_preset(plugin: Any, name: str, curriculum: Any = None) -> Preset:
    """The preset ``name`` for ``plugin``, checked against the plugin's variants.

    Args:
        plugin: the task plugin.
        name: the preset.
        curriculum: the run's curriculum, so that stage names also count as variants.

    Raises:
        PresetError: unknown preset, or a variant the plugin lacks (lists what it has).
    """
    available = presets_for(plugin)
    if name not in available:
        elsewhere = [task for task, table in BUILTIN_PRESETS.items() if name in table]
        hint = f" (it is a preset of task {elsewhere[0]!r})" if elsewhere else ""
        have = ", ".join(available) or "none"
        raise PresetError(
            f"task {plugin.name!r} has no recording preset {name!r}{hint}; its presets: {have}. "
            f"Or record variants directly with --on (variants: "
            f"{', '.join(plugin.variants) or 'none'})"
        )
    preset = available[name]
    missing = [v for v, _ in preset.parts if not _resolves(plugin, curriculum, v)]
    if missing:
        raise PresetError(
            f"preset {name!r} needs variant(s) {missing} that task {plugin.name!r} does not "
            f"provide; its variants: {', '.join(plugin.variants) or 'none'}"
        )
    return preset


def _resolves(plugin: Any, curriculum: Any, variant: str) -> bool:
    if curriculum is None:
        return variant in plugin.variants
    from curriculum_rl.config.errors import ConfigError
    from curriculum_rl.run_objects import resolve_variant

    try:
        resolve_variant(plugin, curriculum, variant)
    except ConfigError:
        return False
    return True


def preset_from_variants(on: str | Sequence[str], episodes: int) -> Preset:
    """An ad-hoc preset: ``episodes`` of each variant of ``on`` (``"a,b"`` or a list)."""
    names = [v.strip() for v in on.split(",")] if isinstance(on, str) else [str(v) for v in on]
    names = [v for v in names if v]
    if not names:
        raise PresetError("no variant given")
    return Preset("+".join(names), tuple((v, int(episodes)) for v in names))


def describe(presets: Mapping[str, Preset]) -> list[str]:
    """One line per preset, for listings."""
    return [
        f"{p.name}: "
        + ", ".join(f"{n} x {v}" for v, n in p.parts)
        + (f" -- {p.description}" if p.description else "")
        for p in presets.values()
    ]
