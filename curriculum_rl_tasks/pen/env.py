"""``PenEnv``: MyoSuite's pen twirl as a batched env (``BatchedEnv`` protocol).

``N`` MyoHand simulators are stepped together (frame skip 5 at 0.002 s: 100 Hz control, 100-step
episodes), and observation, reward and episode statistics are computed for all of them with
array operations. Semantics (MyoSuite 3.0.0's ``basic/hand/pen.py`` and the reward of the Lattice
repository's ``CustomPenEnv`` unless stated):

* Goal. Per episode a goal orientation ``Rg = Rx(x) Ry(y)`` with ``x, y ~ U(goal_rot)`` (Euler z
  = 0) is drawn; the goal is its axis ``Rg e_z`` (the direction the pen should point, bottom ->
  top). The goal position is the pen's start position (MyoSuite's ``eps_ball``), fixed.
* Start. Hand open, palm up (pro-supination -1.5), the pen lying across the palm at its default
  pose with zero velocity. With probability ``rsi_probability`` the pen starts instead turned a
  fraction ``d ~ U(rsi_distance)`` of the way from the goal orientation back to the default one
  (slerp; ``d = 0``: on the goal, a hold), at the start position, raised if needed so that it
  intersects the hand no more than the default start does (the reference RSI interpolates the
  Euler angles, without the lift).
* Observation (``joints``, 83) of step ``k``: the post-physics state -- the 23 hand joint angles,
  pen position, pen joint velocities x dt (3 slides along the pen body's start axes, then 3
  hinge rates), pen axis, goal axis, ``pos_err = pen - start position``, ``rot_err = pen axis -
  goal axis``, muscle activations. The pen's pose is a closed-form function of its joints, so no
  ``mj_kinematics`` is needed after the physics. See :data:`OBS_LAYOUT`.
* Reward ``sum_k w_k r_k`` over :data:`REWARD_TERMS`: ``pos_align = -|pos_err|``, ``rot_align =
  cos`` (of pen and goal axes), ``pos_align_diff`` = previous ``|pos_err|`` - this step's,
  ``rot_align_diff`` = ``cos`` - previous ``cos`` (the reset observation's for the first step),
  ``alive = not dropped``, ``act_reg = -|act| / 39``, ``drop = -dropped``, ``bonus = 1(cos > 0.9)
  + 5(cos > 0.95)`` while not dropped, ``solved = cos > solved_cosine and not dropped``.
* Termination when dropped, ``|pos_err| > drop_threshold`` (or on a physics instability);
  truncation at ``episode_steps``.
* Episode statistics: ``solved_fraction`` = solved steps / ``episode_steps`` (steps after an early
  drop count as unsolved), ``success`` = 1 if solved on more than 5 steps (MyoSuite's
  ``evaluate_success``), ``effort`` = mean of ``|act| / 39`` over the episode's steps,
  ``final_pos_dist`` and ``final_rot_cos`` (at the episode's last step), ``episode_return``,
  ``episode_length``, ``unstable``.

Call :meth:`PenEnv.reset` before the first step. Stepping an env whose episode has ended (without
``reset``) leaves it untouched: same observation, zero reward, the same done flags and episode
statistics again.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from curriculum_rl.envs.rowops import column_stack, row_dot, row_norm
from curriculum_rl_tasks.myohand.draws import scale
from curriculum_rl_tasks.myohand.hand_env import NJ, NU, PROPRIO_HEAD, Rows, obs_layout
from curriculum_rl_tasks.myohand.object_env import Evaluation, EvaluationOne, ObjectTaskEnv
from curriculum_rl_tasks.myohand.object_scene import ObjectScene
from curriculum_rl_tasks.myohand.rotations import euler_to_mat, slerp
from curriculum_rl_tasks.pen import scene as scene_lib
from curriculum_rl_tasks.pen.params import PAPER, REWARD_TERMS, PenEnvConfig, PenParams

_TAIL = (
    ("obj_pos", 3), ("obj_vel_dt", 6), ("obj_rot", 3), ("obj_des_rot", 3), ("obj_err_pos", 3),
    ("obj_err_rot", 3), ("act", NU),
)  # fmt: skip

# Observation layouts: name -> slice. "joints" is MyoSuite's 83-dim layout; "proprio" replaces
# the 23 hand joint angles by the 39 muscle lengths (m), velocities (m/s) and forces (N, negative
# = pulling) at the post-step state, and keeps the rest.
OBS_LAYOUT: dict[str, dict[str, slice]] = {
    "joints": obs_layout((("hand_qpos", NJ),), _TAIL),
    "proprio": obs_layout(PROPRIO_HEAD, _TAIL),
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# Layout of the per-reset vector of uniforms (the RSI draw takes two).
_U_GOAL_ROT, _U_RSI = 0, 2
_U_COUNT = 4
assert REWARD_TERMS == (  # the order PenEnv._evaluate stacks them in
    "pos_align", "rot_align", "pos_align_diff", "rot_align_diff", "alive", "act_reg", "drop",
    "bonus", "solved",
)  # fmt: skip


class PenEnv(ObjectTaskEnv):
    """``num_envs`` pen-twirl simulators stepped together (a ``BatchedEnv``; the arguments are
    :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s)."""

    reward_terms = REWARD_TERMS
    metric_names = ("solved_fraction", "success", "effort", "final_pos_dist", "final_rot_cos")
    params_type = PenParams
    default_params = PAPER
    config_type = PenEnvConfig
    obs_layouts = OBS_LAYOUT
    uniforms = _U_COUNT
    one_env_floats = True

    def _build_scene(self, config: PenEnvConfig) -> ObjectScene:
        return scene_lib.compile_pen(config.hand, config.object_hinge_armature)

    def _allocate(self) -> None:
        super()._allocate()
        n = self.num_envs
        # Per-episode draws beyond every object task's.
        self.goal_axis = np.tile([0.0, 0.0, 1.0], (n, 1))
        self.solved_cosine = np.zeros(n)
        # The last observation's alignment (the diff terms' previous values, final_*).
        self.pos_dist = np.zeros(n)
        self.rot_cos = np.zeros(n)

    # --------------------------------------------------------------- RecordableEnv (optional)

    def step_record(self) -> dict[str, np.ndarray]:
        """The last step's hand state, excitations/activations, reward terms and pen pose."""
        out = super().step_record()
        q = self.qpos[:, self._obj_q]
        out["object_pos"] = self._frame.pose(q)[0]
        out["object_axis"] = self._frame.axis(q)
        return out

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' draws: goal angles and axis, RSI start."""
        out: dict[str, np.ndarray] = {}
        for k in range(2):
            out[f"goal_rot_{k}"] = self.goal_euler[:, k].copy()
        for k in range(3):
            out[f"goal_axis_{k}"] = self.goal_axis[:, k].copy()
        out.update(self._rsi_record())
        return out

    # -------------------------------------------------------------------------- task hooks

    def _start_episode(self, i: int, p: PenParams, u: np.ndarray) -> None:
        euler = np.zeros(3)
        euler[:2] = scale(u[_U_GOAL_ROT : _U_GOAL_ROT + 2], p.goal_rot)
        goal_mat = euler_to_mat(euler)
        if p.goal_distance != 1.0:
            goal_mat = slerp(self._frame.rot, goal_mat, p.goal_distance)
        self.goal_euler[i] = euler
        self.goal_axis[i] = goal_mat[:, 2]
        self.solved_cosine[i] = p.solved_cosine
        self._draw_rsi(i, p, u[_U_RSI : _U_RSI + 2])
        # An RSI start is turned partway back from the goal, at the start position.
        self._reset_to_start(i, goal_mat, self._frame.pos)

    def _observe(self, sel: Rows) -> tuple[np.ndarray, ...]:
        q = self.qpos[sel, self._obj_q]
        pos = self._frame.position(q)
        axis = self._frame.axis(q)
        goal_axis = self.goal_axis[sel]
        pos_err = pos - self._frame.pos
        rot_err = axis - goal_axis
        pos_dist = row_norm(pos_err)
        cos = row_dot(axis, goal_axis)
        return pos, axis, goal_axis, pos_err, rot_err, pos_dist, cos

    def _evaluate(self, sel: Rows) -> Evaluation:
        context = self._observe(sel)
        *_, pos_dist, cos = context
        dropped = pos_dist > self.drop_threshold[sel]
        solved = (cos > self.solved_cosine[sel]) & ~dropped
        act_norm = self._act_norm(sel)
        alive = ~dropped
        bonus = ((cos > 0.9).astype(float) + 5.0 * (cos > 0.95)) * alive
        terms = column_stack(  # in REWARD_TERMS order
            -pos_dist,
            cos,
            self.pos_dist[sel] - pos_dist,
            cos - self.rot_cos[sel],
            alive,
            -act_norm,
            -dropped.astype(float),
            bonus,
            solved,
        )
        return terms, solved, dropped, act_norm, context

    def _observe_one(self, i: int) -> tuple[Any, ...]:
        q = self._object_joints_one(i)
        pos = self._frame.position_floats(q)
        axis = self._frame.axis_floats(q)
        goal_axis = self.goal_axis[i].tolist()
        pos_err = [p - c for p, c in zip(pos, self._frame.pos_floats, strict=True)]
        rot_err = [x - g for x, g in zip(axis, goal_axis, strict=True)]
        e0, e1, e2 = pos_err
        pos_dist = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        cos = axis[0] * goal_axis[0] + axis[1] * goal_axis[1] + axis[2] * goal_axis[2]
        return pos, axis, goal_axis, pos_err, rot_err, pos_dist, cos

    def _evaluate_one(self, i: int) -> EvaluationOne:
        context = self._observe_one(i)
        *_, pos_dist, cos = context
        dropped = pos_dist > float(self.drop_threshold[i])
        solved = cos > float(self.solved_cosine[i]) and not dropped
        act_norm = float(row_norm(self.act[i])) / NU
        alive = not dropped
        bonus = (float(cos > 0.9) + 5.0 * (cos > 0.95)) * alive
        terms = [  # in REWARD_TERMS order
            -pos_dist,
            cos,
            float(self.pos_dist[i]) - pos_dist,
            cos - float(self.rot_cos[i]),
            float(alive),
            -act_norm,
            -float(dropped),
            bonus,
            float(solved),
        ]
        return terms, solved, dropped, act_norm, context

    def _commit_one(self, i: int, context: tuple[Any, ...]) -> None:
        pos, axis, goal_axis, pos_err, rot_err, pos_dist, cos = context
        dt = self.dt
        vel_dt = [v * dt for v in self.qvel[i, self._obj_v].tolist()]
        tail = pos + vel_dt + axis + goal_axis + pos_err + rot_err
        self._write_obs_one(i, tail, "hand_qpos", None)
        self.pos_dist[i] = pos_dist
        self.rot_cos[i] = cos

    def _commit(self, rows: Rows, context: tuple[np.ndarray, ...]) -> None:
        pos, axis, goal_axis, pos_err, rot_err, pos_dist, cos = context
        blocks = self._hand_blocks(rows, "hand_qpos", None)
        blocks += (pos, self.qvel[rows, self._obj_v] * self.dt, axis, goal_axis, pos_err, rot_err)
        blocks.append(self.act[rows])
        self._write_obs(rows, blocks)
        self.pos_dist[rows] = pos_dist
        self.rot_cos[rows] = cos

    def _episode_metrics(self) -> dict[str, np.ndarray]:
        return {"final_pos_dist": self.pos_dist.copy(), "final_rot_cos": self.rot_cos.copy()}
