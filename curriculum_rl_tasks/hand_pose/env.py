"""``HandPoseEnv``: MyoSuite's ``myoHandPoseRandom-v0`` as a batched env (``BatchedEnv`` protocol).

``N`` composed MyoHand simulators are stepped together (frame skip 10 at 0.002 s: 50 Hz control,
100-step episodes); the shared machinery is
:class:`curriculum_rl_tasks.myohand.free_hand_env.FreeHandEnv`.
Semantics (MyoSuite 3.0.0 ``envs/myo/tasks/basic/arm/pose.py`` and ``terms/base_reward.py``
unless stated):

* Reset. Per episode a full-range target ``t* ~ U(ASL_LOW, ASL_HIGH)`` per joint (drawn first,
  as MyoSuite; with ``target_pool = k > 0`` instead one of the first ``k`` of a fixed sequence
  of such draws, :data:`TARGET_POOL`, picked by the draw's first uniform) and a start pose
  ``s`` (``"random"``: ``U(joint range)`` per joint; ``"rest"``: qpos0) are drawn. The target
  is ``t = s + d_t (t* - s)`` with ``d_t = target_distance`` (the reference's
  ``target_distance``, measured from the episode's start; 1 = MyoSuite), and the hand starts at
  ``(1 - d_s) t + d_s s`` with ``d_s = init_distance`` (the reference's SDS reset; 1 = at
  ``s``). Velocities, activations and controls start at 0.
* Observation (``joints``, 108) of step ``k``: the post-physics state -- joint angles, joint
  velocities x dt, ``pose_err = target - qpos`` and the muscle activations. MyoSuite computes the
  same numbers after an extra ``mj_forward``; none of them needs one here (no kinematics at all).
  See :data:`OBS_LAYOUT`.
* Reward ``sum_k w_k r_k`` with ``e = ||target - qpos||`` (23 joints, rad): ``pose = -e``,
  ``bonus = (e < thd) + (e < 1.5 thd)``, ``penalty = -(e > 2 pi)``, ``act_reg = -||act|| / 39``,
  ``solved = (e < thd)``.
* Termination when ``e > far_threshold`` (2 pi; MyoSuite's ``done``) or the physics is unstable;
  truncation at ``episode_steps``.
* Episode statistics: ``solved_fraction`` (solved steps / ``episode_steps``), ``pose_error`` (``e``
  after the last step), ``effort`` (mean ``||act|| / 39``), ``episode_return``,
  ``episode_length``, ``unstable``.
"""

from __future__ import annotations

import numpy as np

from curriculum_rl_tasks.hand_pose.params import (
    ASL_HIGH,
    ASL_LOW,
    MAX_TARGET_POOL,
    MYOSUITE,
    PAPER,
    HandPoseEnvConfig,
    HandPoseParams,
)
from curriculum_rl_tasks.hand_pose.scene import compile_hand_pose
from curriculum_rl_tasks.myohand.draws import scale_each
from curriculum_rl_tasks.myohand.free_hand_env import NJ, FreeHandEnv
from curriculum_rl_tasks.myohand.free_hand_scene import FreeHandScene
from curriculum_rl_tasks.myohand.hand_env import Rows

# Reward terms, in the order of the weight vector (weight_<term> fields of the params).
REWARD_TERMS = ("pose", "bonus", "penalty", "act_reg", "solved")
_ASL_LOW = np.asarray(ASL_LOW)
_ASL_HIGH = np.asarray(ASL_HIGH)
# Per-reset uniforms: the full-range target, then the random start.
_U_TARGET = slice(0, NJ)
_U_START = slice(NJ, 2 * NJ)
# The fixed full-range targets that target_pool picks from (seeded once, the same everywhere).
TARGET_POOL = scale_each(
    np.random.default_rng(20221).random((MAX_TARGET_POOL, NJ)), _ASL_LOW, _ASL_HIGH
)


class HandPoseEnv(FreeHandEnv):
    """``num_envs`` hand-pose simulators stepped together (a ``BatchedEnv``; the arguments are
    :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s); :attr:`target` holds each
    episode's target joint angles."""

    reward_terms = REWARD_TERMS
    error_name = "pose_err"
    error_size = NJ
    draw_size = 2 * NJ
    params_type = HandPoseParams
    default_params = MYOSUITE
    config_type = HandPoseEnvConfig
    metric_names = ("solved_fraction", "pose_error", "effort")

    def _build_scene(self, config: HandPoseEnvConfig) -> FreeHandScene:
        return compile_hand_pose(config.hand)

    def _allocate(self) -> None:
        super()._allocate()
        n = self.num_envs
        self.start_qpos = np.zeros((n, NJ))  # the drawn start (before the SDS blend)
        self.init_qpos = np.zeros((n, NJ))  # where the hand started
        self._jlo = self.scene.jnt_range[:, 0].copy()
        self._jhi = self.scene.jnt_range[:, 1].copy()

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' draws: target, drawn start and initial joint angles."""
        return {
            "target_qpos": self.target.copy(),
            "start_qpos": self.start_qpos.copy(),
            "init_qpos": self.init_qpos.copy(),
        }

    # --------------------------------------------------------------------------- task hooks

    def _draw(self, i: int, p: HandPoseParams, u: np.ndarray) -> np.ndarray:
        if p.target_pool:
            full = TARGET_POOL[min(int(u[0] * p.target_pool), p.target_pool - 1)]
        else:
            full = scale_each(u[_U_TARGET], _ASL_LOW, _ASL_HIGH)
        if p.start == "random":
            start = scale_each(u[_U_START], self._jlo, self._jhi)
        else:
            start = self._rest.copy()
        target = start + p.target_distance * (full - start)
        init = (1.0 - p.init_distance) * target + p.init_distance * start
        self.target[i] = target
        self.start_qpos[i] = start
        self.init_qpos[i] = init
        self._draw_thresholds(i, p.pose_threshold, p.bonus_factor, p.far_threshold)
        return init

    def _error(self, sel: Rows) -> np.ndarray:
        return self.target[sel] - self.qpos[sel]

    def _target_tips(self, i: int) -> np.ndarray:
        # As MyoSuite: the fingertips of the target pose.
        return self._tips_at(i, self.target[i])


OBS_LAYOUT: dict[str, dict[str, slice]] = {
    name: HandPoseEnv.observation_layout(name) for name in ("joints", "proprio")
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# Named parameter presets, for the plugin's variants and the gymnasium ids.
PRESETS = {"myosuite": MYOSUITE, "paper": PAPER}
