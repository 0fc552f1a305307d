"""Which recorded signal the analyses read: the policy's action and the muscle signal, as the
reference recorded them.

Action. Our recorder keeps the policy's mean action unclipped in ``action``; the reference's
datasets held sb3's ``predict`` output, i.e. that mean clipped to the action space ``[-1, 1]``
(every env of this project clips its input to ``[-1, 1]`` too, so the clipped action is what the
env acted on). Analyses that read the ``action`` layer (CSI's PCA, tangling, decoding, UMAP, the
synergies' ``action`` row) clip it by default; ``clip_action=False`` reads the raw mean.

Muscles. The reference's ``muscle_act`` was MyoSuite's ``env.last_ctrl``: the excitation after the
sigmoid muscle mapping, our ``ctrl`` (:data:`MUSCLE_SIGNALS` ``"excitation"``, the default for the
synergies and the active-muscle counts). Our ``muscle_act`` is MuJoCo's activation state
``data.act`` (``"activation"``), which follows ``ctrl`` through the activation dynamics.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from curriculum_rl.analysis.rollout_format import EpisodeSelection

ACTION_FIELD = "action"
ACTION_LOW, ACTION_HIGH = -1.0, 1.0
MUSCLE_SIGNALS = {"excitation": "ctrl", "activation": "muscle_act"}
DEFAULT_MUSCLE_SIGNAL = "excitation"


def clip_action(action: np.ndarray) -> np.ndarray:
    """``action`` clipped to the action space ``[-1, 1]`` (dtype kept)."""
    a = np.asarray(action)
    return np.clip(a, ACTION_LOW, ACTION_HIGH).astype(a.dtype, copy=False)


def muscle_field(signal: str) -> str:
    """The dataset field of a muscle signal (``"excitation"`` -> ``ctrl``, ``"activation"`` ->
    ``muscle_act``); any other name is taken as a field name."""
    return MUSCLE_SIGNALS.get(signal, signal)


def has_muscles(ds: Any) -> bool:
    """Whether the recording has muscles: its env records the activation state ``muscle_act``
    (a task without muscles may still record a ``ctrl``, e.g. the point mass's force command,
    which is no muscle excitation)."""
    return MUSCLE_SIGNALS["activation"] in ds.step_fields


def read_layer(
    ds: Any, name: str, episodes: EpisodeSelection = None, *, clip: bool = True
) -> np.ndarray:
    """A per-step field ``[rows, ...]``; the ``action`` layer clipped to ``[-1, 1]`` unless
    ``clip=False``."""
    x = ds.field(name, episodes)
    return clip_action(x) if clip and name == ACTION_FIELD else x


def clipped_action(ds: Any, episodes: np.ndarray) -> np.ndarray:
    """A synergy :data:`~curriculum_rl.analysis.synergies.Quantity`: the clipped action."""
    return read_layer(ds, ACTION_FIELD, episodes)
