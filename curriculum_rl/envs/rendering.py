"""Offscreen MuJoCo renderers, cached per model and closed explicitly.

A ``mujoco.Renderer`` holds an OpenGL context. Left to the garbage collector, renderers kept in
module-level caches are freed at interpreter exit, after OSMesa has torn its context down
("Exception ignored in Renderer.__del__ / GLContext.__del__"); :func:`close_all_renderers`
closes every cache's renderers while the context still exists (``record_video`` calls it).
"""

from __future__ import annotations

import weakref
from typing import Any

_CACHES: weakref.WeakSet[RendererCache] = weakref.WeakSet()


class RendererCache:
    """``mujoco.Renderer`` objects keyed by model and image size."""

    def __init__(self) -> None:
        self._renderers: dict[tuple[int, int, int], Any] = {}
        _CACHES.add(self)

    def get(self, model: Any, width: int, height: int) -> Any:
        """The renderer of ``model`` at ``width`` x ``height`` (made on first use)."""
        import mujoco

        key = (id(model), int(width), int(height))
        renderer = self._renderers.get(key)
        if renderer is None:
            renderer = self._renderers[key] = mujoco.Renderer(model, height=height, width=width)
        return renderer

    def close(self) -> None:
        """Close and forget every renderer of this cache."""
        renderers, self._renderers = list(self._renderers.values()), {}
        for renderer in renderers:
            renderer.close()


def close_all_renderers() -> None:
    """Close the renderers of every cache (before the interpreter exits)."""
    for cache in list(_CACHES):
        cache.close()
