"""Stage params of a gymnasium-backed task: a frozen dataclass with one field per declared knob.

The class is made from the knob declarations at run time (so ``curriculum.stages`` entries name
knobs directly: ``params: {reset_noise_scale: 0.05}``). Instances pickle by value (knob names and
defaults plus the values), so env worker processes rebuild the same class.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from curriculum_rl.gymnasium_task.config import KnobSpec

_CLASSES: dict[tuple[tuple[str, Any], ...], type] = {}


@dataclasses.dataclass(frozen=True)
class GymParams:
    """Base of every knob params class (it has no knobs itself)."""

    def knob_values(self) -> dict[str, Any]:
        """Knob name -> value."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __reduce__(self) -> tuple[Any, ...]:
        return _rebuild, (_signature_of(type(self)), self.knob_values())


def _hashable(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    if isinstance(value, Mapping):
        raise TypeError("a knob default may not be a mapping")
    return value


def _signature_of(cls: type) -> tuple[tuple[str, Any], ...]:
    return tuple((f.name, f.default) for f in dataclasses.fields(cls))


def params_type(knobs: Mapping[str, KnobSpec]) -> type[GymParams]:
    """The params class of these knobs (the same class object for the same names and defaults)."""
    signature = tuple((name, _hashable(spec.default)) for name, spec in knobs.items())
    cls = _CLASSES.get(signature)
    if cls is None:
        cls = dataclasses.make_dataclass(
            "GymParams",
            [(name, Any, dataclasses.field(default=default)) for name, default in signature],
            bases=(GymParams,),
            frozen=True,
        )
        cls.__module__ = __name__
        _CLASSES[signature] = cls
    return cls


def default_params(knobs: Mapping[str, KnobSpec]) -> GymParams:
    """Every knob at its default."""
    return params_type(knobs)()


def _rebuild(signature: tuple[tuple[str, Any], ...], values: dict[str, Any]) -> GymParams:
    return params_type({name: KnobSpec(default=default) for name, default in signature})(**values)
