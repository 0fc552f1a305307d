"""``HandReachEnv``: MyoSuite's ``myoHandReachRandom-v0`` as a batched env (``BatchedEnv``).

``N`` composed MyoHand simulators are stepped together (frame skip 10 at 0.002 s: 50 Hz control,
100-step episodes); the shared machinery is
:class:`curriculum_rl_tasks.myohand.free_hand_env.FreeHandEnv`.
Semantics (MyoSuite 3.0.0 ``envs/myo/tasks/basic/arm/reach.py`` and
``terms/base_reward.py:multi_site_reach_reward`` unless stated):

* Reset. The hand starts open at qpos0 with zero velocity and activation. Per episode each of the
  five fingertip targets is drawn as ``tip0 + r (U(box) - tip0)``, ``tip0`` the tip's start
  position, ``box`` MyoSuite's box and ``r = target_region`` (1 = MyoSuite's ``U(box)``).
* Observation (``joints``, 115) of step ``k``: the post-physics state -- joint angles, joint
  velocities x dt, the five fingertip positions (world, m), ``reach_err = targets - tips`` and
  the muscle activations. MyoSuite reads the tips after an extra ``mj_forward``; here
  ``mj_kinematics`` gives the same positions (7 us instead of ~90 us). See :data:`OBS_LAYOUT`.
* Reward ``sum_k w_k r_k`` with ``e = ||targets - tips||`` (the norm of the 15-D error; the
  issue's "summed tip distance" is this norm, as in MyoSuite): ``reach = -e``,
  ``bonus = (e < 2 thd) + (e < thd)``, ``penalty = -(e > far)`` from step ``far_check_step`` on,
  ``act_reg = -||act|| / 39`` (weight 0), ``solved = (e < thd)``; thd = 0.0125 * 5, far = 0.075 * 5.
* Termination when ``e > far`` from step 2 on (MyoSuite tests ``data.time > 2 dt``; the
  accumulated time of step 2 is 0.04000000000000002, so the test first holds at step 2), or when
  the physics is unstable; truncation at ``episode_steps``.
* Episode statistics: ``solved_fraction`` (solved steps / ``episode_steps``), ``reach_error``
  (``e`` after the last step), ``effort`` (mean ``||act|| / 39``), ``episode_return``,
  ``episode_length``, ``unstable``.
"""

from __future__ import annotations

import numpy as np

from curriculum_rl_tasks.hand_reach.params import (
    MYOSUITE,
    TARGET_BOXES,
    HandReachEnvConfig,
    HandReachParams,
)
from curriculum_rl_tasks.hand_reach.scene import compile_hand_reach
from curriculum_rl_tasks.myohand.draws import scale_each
from curriculum_rl_tasks.myohand.free_hand_env import FreeHandEnv
from curriculum_rl_tasks.myohand.free_hand_scene import NTIP, FreeHandScene
from curriculum_rl_tasks.myohand.hand_env import Rows

# Reward terms, in the order of the weight vector (weight_<term> fields of the params).
REWARD_TERMS = ("reach", "bonus", "penalty", "act_reg", "solved")
BOX_LOW = np.array([lo for lo, _ in TARGET_BOXES]).ravel()
BOX_HIGH = np.array([hi for _, hi in TARGET_BOXES]).ravel()


class HandReachEnv(FreeHandEnv):
    """``num_envs`` hand-reach simulators stepped together (a ``BatchedEnv``; the arguments are
    :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s); :attr:`target` holds each
    episode's five fingertip targets (world, m)."""

    reward_terms = REWARD_TERMS
    error_name = "reach_err"
    error_size = 3 * NTIP
    task_blocks = (("tip_pos", 3 * NTIP),)
    needs_tips = True
    draw_size = 3 * NTIP
    params_type = HandReachParams
    default_params = MYOSUITE
    config_type = HandReachEnvConfig
    metric_names = ("solved_fraction", "reach_error", "effort")

    def _build_scene(self, config: HandReachEnvConfig) -> FreeHandScene:
        return compile_hand_reach(config.hand)

    def _allocate(self) -> None:
        super()._allocate()
        self.far_check_step = np.zeros(self.num_envs, dtype=np.int64)
        self._tip0 = self.scene.tip0.ravel().copy()

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' five targets (world, m), ``[N, 15]``."""
        return {"target_pos": self.target.copy()}

    # --------------------------------------------------------------------------- task hooks

    def _draw(self, i: int, p: HandReachParams, u: np.ndarray) -> np.ndarray:
        full = scale_each(u, BOX_LOW, BOX_HIGH)
        self.target[i] = self._tip0 + p.target_region * (full - self._tip0)
        self._draw_thresholds(i, p.reach_threshold, p.bonus_factor, p.far_threshold)
        self.far_check_step[i] = p.far_check_step
        return self._rest

    def _error(self, sel: Rows) -> np.ndarray:
        return self.target[sel] - self.tips[sel]

    def _far(self, sel: Rows, dist: np.ndarray) -> np.ndarray:
        # MyoSuite's done and penalty only from step far_check_step on.
        return super()._far(sel, dist) & (self.counter[sel] >= self.far_check_step[sel])

    def _task_obs(self, rows: Rows) -> tuple[np.ndarray, ...]:
        return (self.tips[rows],)

    def _target_tips(self, i: int) -> np.ndarray:
        return self.target[i].reshape(NTIP, 3)


OBS_LAYOUT: dict[str, dict[str, slice]] = {
    name: HandReachEnv.observation_layout(name) for name in ("joints", "proprio")
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# Named parameter presets, for the plugin's variants and the gymnasium ids.
PRESETS = {"myosuite": MYOSUITE}
