"""Reference pin: the authors' own trained SDS step-01 policy holds the balls here.

Evaluated deterministically on the task it was trained for (stage ``01_hold``: static targets,
the reference's RSI, drop threshold 1.25), it scored 192.8 steps / 0.844 solved in MyoSuite 3.0
with the reference's semantics (the policy's README) and, before the parity fixes (F1, F2, F4),
110 steps / 0.22 here. Like the physics pin, this catches any later change to the env or the
import that moves what the authors' policy does here; ``bench/reference_policies.py`` measures
the same side by side with MyoSuite.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.helpers import reference_policy_dir

EPISODES, SEED = 20, 0
# Measured with these seeds on this checkout (mujoco 3.17, myo-sim 0.2.4); with 20 episodes the
# standard errors are about 4 steps and 0.05, so the tolerances allow for platform noise only.
PINNED_LENGTH, PINNED_SOLVED = 195.90, 0.782
LENGTH_TOLERANCE, SOLVED_TOLERANCE = 8.0, 0.06


def test_the_authors_step_01_policy_holds_the_balls_here(tmp_path) -> None:
    from curriculum_rl.interop.sb3 import import_sb3
    from curriculum_rl.train.checkpoint import load_checkpoint_context
    from curriculum_rl.train.evaluation import run_episodes

    reference = reference_policy_dir()
    result = import_sb3(reference, reference / "env.pkl", tmp_path / "run", "baoding", "sds", 0)
    ctx = load_checkpoint_context(result.checkpoint)
    _, params = ctx.variant("01_hold")
    torch.set_num_threads(1)
    env = ctx.make_env(10, params, SEED)
    try:
        stats = run_episodes(env, ctx.actor, EPISODES, SEED, exact=True)
    finally:
        env.close()
    length = float(np.mean(stats["episode_length"]))
    solved = float(np.mean(stats["solved_fraction"]))
    print(f"step-01 policy here: {length:.2f} steps, solved {solved:.4f}")
    assert length == pytest.approx(PINNED_LENGTH, abs=LENGTH_TOLERANCE)
    assert solved == pytest.approx(PINNED_SOLVED, abs=SOLVED_TOLERANCE)
