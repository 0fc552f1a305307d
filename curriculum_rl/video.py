"""Episode videos: one frame per control step, at the env's control rate.

MP4 (H.264) through imageio's ffmpeg plugin (imageio-ffmpeg, a dependency, bundles an ffmpeg
binary). Where that binary cannot run (a platform without an imageio-ffmpeg wheel), an animated
GIF written by Pillow instead: palette-quantised, so larger and coarser than MP4, and timed in
GIF's 10 ms steps (40 Hz plays at 50 fps).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def video_fps(env: Any) -> int:
    """Frames per second of a video with one frame per control step: ``1 / dt`` of the env
    (Baoding 40, pen and reorient 100)."""
    dt = getattr(env, "dt", None) or getattr(env, "control_dt", None)
    if not dt:
        raise ValueError(f"{type(env).__name__} has no control step dt; cannot time a video")
    return max(1, int(round(1.0 / float(dt))))


def mp4_available() -> bool:
    """Whether imageio's ffmpeg plugin and its ffmpeg binary are there."""
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


def write_video(frames: list[np.ndarray], out: Path, fps: int) -> Path:
    """Write ``frames`` (RGB ``[H, W, 3]`` uint8) to ``out`` as MP4, or as GIF beside it when no
    MP4 encoder is installed; returns the file written."""
    if not frames:
        raise ValueError("no frames to write")
    out = Path(out)
    if mp4_available():
        import imageio.v2 as imageio

        path = out.with_suffix(".mp4")
        # macro_block_size 1: any frame size, no resizing to multiples of 16.
        imageio.mimwrite(path, frames, fps=fps, codec="libx264", macro_block_size=1)
        return path
    from PIL import Image

    path = out.with_suffix(".gif")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
    )
    return path


def record_video(
    plugin: Any, actor: Any, params: Any, env_config: Any, seed: int, out: Path
) -> Path:
    """Render one deterministic episode to a video (MP4, or GIF where no ffmpeg can run; see
    :func:`write_video`)."""
    from curriculum_rl.config.errors import ConfigError
    from curriculum_rl.envs.rendering import close_all_renderers
    from curriculum_rl.train.evaluation import run_episodes

    if plugin.render is None:
        raise ConfigError(f"task {plugin.name!r} has no renderer; evaluate.video is unavailable")
    env = plugin.make_env(1, params, env_config, seed)
    frames: list[np.ndarray] = []
    try:
        env.set_params(params)
        run_episodes(env, actor, 1, seed, on_step=lambda _: frames.append(plugin.render(env, 0)))
        fps = video_fps(env)
    finally:
        close_all_renderers()  # while the GL context still exists (not at interpreter exit)
        env.close()
    return write_video(frames, out, fps)
