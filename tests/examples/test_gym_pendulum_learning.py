"""The learning check of the gymnasium example: a reward-weight curriculum beats no curriculum.

``double_pendulum``'s final reward pays a survival bonus (0.7) barely above the distance
penalty of the upright pose, so from scratch the policy learns to fall; ``survival_bonus``
starts at the env's bonus of 10 and lowers it. At equal frames the curriculum must have promoted
at least once and balance for whole episodes on the final task far more often than ``none``.
"""

from __future__ import annotations

import time

import pytest

from curriculum_rl import list_tasks
from curriculum_rl.train.checkpoint import load_checkpoint_context
from curriculum_rl.train.evaluation import EvalResult, run_episodes
from curriculum_rl.train.run_dir import read_timeline
from curriculum_rl.train.trainer import train
from tests.helpers import compose

FRAMES = 163_840


def _final_task_success(run_dir) -> float:
    ctx = load_checkpoint_context(run_dir)
    _, params = ctx.variant("last")
    env = ctx.make_env(16, params, 7)
    try:
        env.set_params(params)
        stats = run_episodes(env, ctx.actor, 32, 7, exact=True)
    finally:
        env.close()
    return EvalResult(stats).summary("")["success"]


@pytest.mark.slow
def test_the_survival_bonus_curriculum_beats_none_on_the_final_task(tmp_path):
    if "double_pendulum" not in list_tasks():
        pytest.skip("the example plugin is not installed: pip install -e examples/gym_pendulum")
    start = time.time()
    success = {}
    for curriculum in ("survival_bonus", "none"):
        cfg = compose(
            [
                "task=double_pendulum",
                f"curriculum={curriculum}",
                f"total_frames={FRAMES}",
                "logger.progress=false",
                "logger.plot=false",
                "seed=0",
            ]
        )
        train(cfg, tmp_path / curriculum)
        success[curriculum] = _final_task_success(tmp_path / curriculum)
    minutes = (time.time() - start) / 60
    timeline = read_timeline(tmp_path / "survival_bonus" / "timeline.csv")
    assert len(timeline) >= 2, f"no promotion in {FRAMES} frames: {timeline}"
    assert success["survival_bonus"] >= 0.6, success
    assert success["survival_bonus"] >= success["none"] + 0.4, success
    print(
        f"{FRAMES} frames each, {minutes:.1f} min for both; first promotion at "
        f"{timeline[1]['start_frame']} frames; final-task success {success}"
    )
