"""Episode videos: MP4 by default, a GIF where no ffmpeg can run, one frame per control step."""

from __future__ import annotations

import numpy as np
import pytest

from curriculum_rl import video


def _frames(n: int = 12) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (36, 48, 3), dtype=np.uint8) for _ in range(n)]


def test_without_an_mp4_encoder_a_gif_is_written(tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(video, "mp4_available", lambda: False)
    path = video.write_video(_frames(), tmp_path / "episode.mp4", fps=40)
    assert path.suffix == ".gif"
    with Image.open(path) as gif:
        assert gif.n_frames == 12 and gif.size == (48, 36)


def test_an_mp4_is_written_by_default(tmp_path):
    assert video.mp4_available(), "imageio-ffmpeg is a dependency: its ffmpeg must run here"
    path = video.write_video(_frames(), tmp_path / "episode.mp4", fps=40)
    assert path.suffix == ".mp4" and path.stat().st_size > 1000
    import imageio.v2 as imageio

    reader = imageio.get_reader(path)
    assert reader.get_meta_data()["fps"] == 40
    assert sum(1 for _ in reader) == 12


@pytest.mark.parametrize(("env_id", "fps"), [("BaodingP1-v0", 40), ("Pen-v0", 100)])
def test_gymnasium_views_declare_their_render_rate(env_id, fps):
    import gymnasium as gym

    import curriculum_rl_tasks.baoding  # noqa: F401  (registers the ids)
    import curriculum_rl_tasks.pen  # noqa: F401

    env = gym.make(f"curriculum_rl/{env_id}")
    try:
        assert env.unwrapped.metadata["render_fps"] == fps
    finally:
        env.close()
