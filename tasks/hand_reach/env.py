"""``HandReachEnv``: MyoSuite's ``myoHandReachRandom-v0`` as a batched env (``BatchedEnv``).

``N`` composed MyoHand simulators are stepped together (frame skip 10 at 0.002 s: 50 Hz control,
100-step episodes); the shared machinery is :class:`curriculum_rl_tasks.free_hand.FreeHandEnv`.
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

from curriculum_rl_tasks.free_hand import NTIP, FreeHandEnv, scale, score_terms
from curriculum_rl_tasks.hand_env import Rows
from curriculum_rl_tasks.hand_reach.model import compile_hand_reach
from curriculum_rl_tasks.hand_reach.params import (
    MYOSUITE,
    TARGET_BOXES,
    HandReachEnvConfig,
    HandReachParams,
)

# Reward terms, in the order of the weight vector (weight_<term> fields of the params).
REWARD_TERMS = ("reach", "bonus", "penalty", "act_reg", "solved")
BOX_LOW = np.array([lo for lo, _ in TARGET_BOXES]).ravel()
BOX_HIGH = np.array([hi for _, hi in TARGET_BOXES]).ravel()


class HandReachEnv(FreeHandEnv):
    """``num_envs`` hand-reach simulators stepped together (a ``BatchedEnv``).

    Args:
        num_envs: number of simulators.
        params: task parameters of the first episodes (see :meth:`set_params`).
        config: run-wide options (observation variant, action map, threads, hand build).
        seed: seed of the per-env random generators (see :meth:`seed`).
    """

    reward_terms = REWARD_TERMS
    error_name = "reach_err"
    error_size = 3 * NTIP
    task_blocks = (("tip_pos", 3 * NTIP),)
    needs_tips = True
    draw_size = 3 * NTIP
    params_type = HandReachParams
    metric_names = ("solved_fraction", "reach_error", "effort")

    def __init__(
        self,
        num_envs: int,
        params: HandReachParams = MYOSUITE,
        config: HandReachEnvConfig | None = None,
        seed: int = 0,
    ) -> None:
        config = config or HandReachEnvConfig()
        super().__init__(num_envs, params, config, seed, compile_hand_reach(config.hand))
        n = self.num_envs
        self.target = np.zeros((n, 3 * NTIP))  # this episode's five targets (world, m)
        self.threshold = np.zeros(n)
        self.bonus_threshold = np.zeros(n)
        self.far_threshold = np.zeros(n)
        self.far_check_step = np.zeros(n, dtype=np.int64)
        self._tip0 = self.scene.tip0.ravel().copy()
        self._rest = np.asarray(self.scene.model.qpos0[: self.qpos.shape[1]], dtype=np.float64)

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' five targets (world, m), ``[N, 15]``."""
        return {"target_pos": self.target.copy()}

    # --------------------------------------------------------------------------- task hooks

    def _draw(self, i: int, p: HandReachParams, u: np.ndarray) -> np.ndarray:
        full = scale(u, BOX_LOW, BOX_HIGH)
        self.target[i] = self._tip0 + p.target_region * (full - self._tip0)
        self.threshold[i] = p.reach_threshold
        self.bonus_threshold[i] = p.bonus_factor * p.reach_threshold
        self.far_threshold[i] = p.far_threshold
        self.far_check_step[i] = p.far_check_step
        self.weights[i] = (
            p.weight_reach, p.weight_bonus, p.weight_penalty, p.weight_act_reg, p.weight_solved
        )  # fmt: skip
        return self._rest

    def _error(self, sel: Rows) -> np.ndarray:
        return self.target[sel] - self.tips[sel]

    def _score(
        self, sel: Rows, dist: np.ndarray, act_norm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        solved = dist < self.threshold[sel]
        far = (dist > self.far_threshold[sel]) & (self.counter[sel] >= self.far_check_step[sel])
        near = dist < self.bonus_threshold[sel]
        return score_terms(dist, solved, near, far, act_norm), solved, far

    def _task_obs(self, rows: Rows) -> tuple[np.ndarray, ...]:
        return (self.tips[rows],)

    def _target_tips(self, i: int) -> np.ndarray:
        return self.target[i].reshape(NTIP, 3)


OBS_LAYOUT: dict[str, dict[str, slice]] = {
    name: HandReachEnv.obs_layout(name) for name in ("joints", "proprio")
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# Named parameter presets, for the plugin's variants and the gymnasium ids.
PRESETS = {"myosuite": MYOSUITE}


def make_env(
    num_envs: int, params: HandReachParams, env_config: HandReachEnvConfig, seed: int
) -> HandReachEnv:
    """The plugin's env factory: ``num_envs`` hand-reach simulators seeded with ``seed``."""
    return HandReachEnv(num_envs, params, env_config, seed)
