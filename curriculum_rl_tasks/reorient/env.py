"""``ReorientEnv``: MyoChallenge-2022 die reorientation as a batched env (``BatchedEnv`` protocol).

``N`` MyoHand simulators are stepped together (frame skip 5 at 0.002 s: 100 Hz control, 150-step
episodes), and observation, reward and episode statistics are computed for all of them with
array operations. Semantics (MyoSuite 3.0.0's ``challenge/reorient.py`` and the reward of the
Lattice repository's ``CustomReorientEnv`` unless stated):

* Goal. Per episode a goal position ``g = target_start + U(goal_pos)^3`` (world frame, where the
  goal die is displayed, 10 cm to the side of the die) and a goal orientation ``Rg = Rx Ry Rz``
  of three Euler angles ``U(goal_rot)`` are drawn.
* Start. Hand open, palm up (pro-supination -1.5), the die at its default pose with zero
  velocity. With probability ``rsi_probability`` the die starts instead a fraction ``d ~
  U(rsi_distance)`` of the way from the goal back to the default pose (position linearly,
  orientation by slerp; ``d = 0`` puts it on the goal: a hold), raised if needed so that it
  intersects the hand no more than the default start does (the reference RSI interpolates the
  same way, without the lift).
* Observation (``joints``, 102) of step ``k``: the post-physics state -- hand joint angles but the
  last (``md5_flexion``), hand joint velocities x dt, die position, goal position, position error
  ``pos_err = g - die - offset`` (offset = the 10 cm display offset), die orientation and goal
  orientation as intrinsic x-y'-z'' Euler angles (MyoSuite's ``mat2euler``), ``rot_err = goal
  angles - die angles`` (not wrapped, as in MyoSuite), muscle activations. The die's pose is a
  closed-form function of its joints
  (:class:`curriculum_rl_tasks.myohand.object_frame.ObjectFrame`), so no ``mj_kinematics`` is
  needed after the physics. See :data:`OBS_LAYOUT`.
* Reward ``sum_k w_k r_k`` over :data:`REWARD_TERMS`: ``pos_dist = -|pos_err|``, ``rot_dist =
  -|rot_err|``, ``pos_dist_diff`` / ``rot_dist_diff`` = previous distance - this step's (the
  reset observation's for the first step), ``alive = not dropped``, ``solved = |pos_err| <
  pos_threshold and |rot_err| < rot_threshold and not dropped``, ``bonus = 1(|pos_err| < 2
  pos_threshold) + 1(|pos_err| < pos_threshold)``, ``act_reg = -|act| / 39``, ``penalty =
  -dropped``.
* Termination when dropped, ``|pos_err| > drop_threshold`` (or on a physics instability);
  truncation at ``episode_steps``.
* Episode statistics: ``solved_fraction`` = solved steps / ``episode_steps`` (as Baoding's: steps
  after an early drop count as unsolved), ``success`` = 1 if solved on more than 5 steps
  (MyoSuite's die score), ``effort`` = mean of ``|act| / 39`` over the episode's steps,
  ``final_pos_dist`` and ``final_rot_dist`` (the errors at the episode's last step),
  ``episode_return``, ``episode_length``, ``unstable``.

Call :meth:`ReorientEnv.reset` before the first step. Stepping an env whose episode has ended
(without ``reset``) leaves it untouched: same observation, zero reward, the same done flags and
episode statistics again.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from curriculum_rl.envs.rowops import column_stack, row_norm
from curriculum_rl_tasks.myohand.draws import scale
from curriculum_rl_tasks.myohand.hand_env import NJ, NU, PROPRIO_HEAD, Rows, obs_layout
from curriculum_rl_tasks.myohand.object_env import Evaluation, EvaluationOne, ObjectTaskEnv
from curriculum_rl_tasks.myohand.rotations import euler_to_mat, mat_to_euler
from curriculum_rl_tasks.reorient import scene as scene_lib
from curriculum_rl_tasks.reorient.params import (
    NOMINAL_FRICTION,
    PAPER,
    REWARD_TERMS,
    ReorientEnvConfig,
    ReorientParams,
)

_TAIL = (
    ("obj_pos", 3), ("goal_pos", 3), ("pos_err", 3), ("obj_rot", 3), ("goal_rot", 3),
    ("rot_err", 3), ("act", NU),
)  # fmt: skip

# Observation layouts: name -> slice. "joints" is MyoSuite's 102-dim layout; "proprio" replaces
# the hand's 22 joint angles and 23 velocities by the 39 muscle lengths (m), velocities (m/s) and
# forces (N, negative = pulling) at the post-step state, and keeps the rest.
OBS_LAYOUT: dict[str, dict[str, slice]] = {
    "joints": obs_layout((("hand_qpos", NJ - 1), ("hand_qvel_dt", NJ)), _TAIL),
    "proprio": obs_layout(PROPRIO_HEAD, _TAIL),
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# Layout of the per-reset vector of uniforms (the RSI draw takes two).
_U_GOAL_POS, _U_GOAL_ROT, _U_RSI, _U_SIZE, _U_MASS, _U_FRICTION = 0, 3, 6, 8, 9, 10
_U_COUNT = 13
assert REWARD_TERMS == (  # the order ReorientEnv._evaluate stacks them in
    "pos_dist", "rot_dist", "pos_dist_diff", "rot_dist_diff", "alive", "solved", "bonus",
    "act_reg", "penalty",
)  # fmt: skip


class ReorientEnv(ObjectTaskEnv):
    """``num_envs`` die-reorientation simulators stepped together (a ``BatchedEnv``; the
    arguments are :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s)."""

    reward_terms = REWARD_TERMS
    metric_names = ("solved_fraction", "success", "effort", "final_pos_dist", "final_rot_dist")
    params_type = ReorientParams
    default_params = PAPER
    config_type = ReorientEnvConfig
    obs_layouts = OBS_LAYOUT
    uniforms = _U_COUNT
    one_env_floats = True
    scene: scene_lib.DieScene

    def _build_scene(self, config: ReorientEnvConfig) -> scene_lib.DieScene:
        return scene_lib.compile_die(config.hand, config.object_hinge_armature)

    def _allocate(self) -> None:
        super()._allocate()
        n = self.num_envs
        self._offset = self.scene.goal_offset
        self._offset_floats = self._offset.tolist()
        self._target_start = self._frame.pos + self._offset
        # Per-episode draws beyond every object task's.
        self.goal_pos = np.tile(self._target_start, (n, 1))
        self.goal_mat = np.tile(np.eye(3), (n, 1, 1))
        self.pos_threshold = np.zeros(n)
        self.rot_threshold = np.zeros(n)
        # Die physics currently in each model: size change, mass, friction (3).
        self.die_physics = np.tile(scene_lib.nominal_physics(), (n, 1))
        # The last observation's distances (the diff terms' previous values, final_*): the
        # columns of one array, which each observation writes at once.
        self._dists = np.zeros((n, 2))
        self.pos_dist, self.rot_dist = self._dists[:, 0], self._dists[:, 1]

    # --------------------------------------------------------------- RecordableEnv (optional)

    def step_record(self) -> dict[str, np.ndarray]:
        """The last step's hand state, excitations/activations, die pose and reward terms."""
        pos, rot = self._frame.pose(self.qpos[:, self._obj_q])
        out = super().step_record()
        out["object_pos"] = pos
        out["object_rot"] = mat_to_euler(rot)
        return out

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' draws: goal offset and angles, RSI start, die physics."""
        out: dict[str, np.ndarray] = {}
        for k in range(3):
            out[f"goal_pos_{k}"] = self.goal_pos[:, k] - self._target_start[k]
        for k in range(3):
            out[f"goal_rot_{k}"] = self.goal_euler[:, k].copy()
        out.update(self._rsi_record())
        out["size_change"] = self.die_physics[:, 0].copy()
        out["mass"] = self.die_physics[:, 1].copy()
        for k in range(3):
            out[f"friction_{k}"] = self.die_physics[:, 2 + k].copy()
        return out

    # -------------------------------------------------------------------------- task hooks

    def _start_episode(self, i: int, p: ReorientParams, u: np.ndarray) -> None:
        goal_pos = self._target_start + scale(u[_U_GOAL_POS : _U_GOAL_POS + 3], p.goal_pos)
        goal_mat = euler_to_mat(scale(u[_U_GOAL_ROT : _U_GOAL_ROT + 3], p.goal_rot))
        s = p.size_change
        physics = np.empty(5)
        physics[0] = scale(u[_U_SIZE], (-s, s))
        physics[1] = scale(u[_U_MASS], p.mass)
        delta = np.asarray(p.friction_delta)
        physics[2:] = NOMINAL_FRICTION + delta * (2.0 * u[_U_FRICTION : _U_FRICTION + 3] - 1.0)

        self.goal_pos[i] = goal_pos
        self.goal_mat[i] = goal_mat
        self.goal_euler[i] = mat_to_euler(goal_mat)
        self._draw_rsi(i, p, u[_U_RSI : _U_RSI + 2])
        self.pos_threshold[i] = p.pos_threshold
        self.rot_threshold[i] = p.rot_threshold
        if not np.array_equal(physics, self.die_physics[i]):
            own = self.sim.writable_model(i)
            scene_lib.set_die_physics(own, self.scene, physics[0], physics[1], physics[2:])
            self.die_physics[i] = physics
        # The goal is compared with the die minus the display offset; an RSI start lies partway
        # between that spot and the default pose.
        self._reset_to_start(i, goal_mat, goal_pos - self._offset, goal_pos)

    def _observe(self, sel: Rows) -> tuple[np.ndarray, ...]:
        q = self.qpos[sel, self._obj_q]
        pos = self._frame.position(q)
        euler = self._frame.euler(q)
        goal_pos, goal_euler = self.goal_pos[sel], self.goal_euler[sel]
        err = np.empty(pos.shape[:-1] + (2, 3))  # pos_err, rot_err
        pos_err, rot_err = err[..., 0, :], err[..., 1, :]
        np.subtract(goal_pos, pos, out=pos_err)
        pos_err -= self._offset
        np.subtract(goal_euler, euler, out=rot_err)
        return pos, euler, goal_pos, goal_euler, pos_err, rot_err, row_norm(err)

    def _evaluate(self, sel: Rows) -> Evaluation:
        context = self._observe(sel)
        dists = context[-1]  # [..., 2]: pos_dist, rot_dist
        pos_dist, rot_dist = dists[..., 0], dists[..., 1]
        pos_th = self.pos_threshold[sel]
        dropped = pos_dist > self.drop_threshold[sel]
        near = pos_dist < pos_th
        solved = near & (rot_dist < self.rot_threshold[sel]) & ~dropped
        act_norm = self._act_norm(sel)
        terms = column_stack(  # in REWARD_TERMS order
            -pos_dist,
            -rot_dist,
            self.pos_dist[sel] - pos_dist,
            self.rot_dist[sel] - rot_dist,
            ~dropped,
            solved,
            (pos_dist < 2.0 * pos_th).astype(float) + near,
            -act_norm,
            -dropped.astype(float),
        )
        return terms, solved, dropped, act_norm, context

    def _observe_one(self, i: int) -> tuple[Any, ...]:
        q = self._object_joints_one(i)
        pos = self._frame.position_floats(q)
        euler = self._frame.euler_floats(q)
        goal_pos, goal_euler = self.goal_pos[i].tolist(), self.goal_euler[i].tolist()
        pos_err = [g - p - o for g, p, o in zip(goal_pos, pos, self._offset_floats, strict=True)]
        rot_err = [g - e for g, e in zip(goal_euler, euler, strict=True)]
        e0, e1, e2 = pos_err
        r0, r1, r2 = rot_err
        dists = (math.sqrt(e0 * e0 + e1 * e1 + e2 * e2), math.sqrt(r0 * r0 + r1 * r1 + r2 * r2))
        return pos, euler, goal_pos, goal_euler, pos_err, rot_err, dists

    def _evaluate_one(self, i: int) -> EvaluationOne:
        context = self._observe_one(i)
        pos_dist, rot_dist = context[-1]
        pos_th = float(self.pos_threshold[i])
        dropped = pos_dist > float(self.drop_threshold[i])
        near = pos_dist < pos_th
        solved = near and rot_dist < float(self.rot_threshold[i]) and not dropped
        act_norm = float(row_norm(self.act[i])) / NU
        terms = [  # in REWARD_TERMS order
            -pos_dist,
            -rot_dist,
            float(self.pos_dist[i]) - pos_dist,
            float(self.rot_dist[i]) - rot_dist,
            float(not dropped),
            float(solved),
            float(pos_dist < 2.0 * pos_th) + near,
            -act_norm,
            -float(dropped),
        ]
        return terms, solved, dropped, act_norm, context

    def _commit_one(self, i: int, context: tuple[Any, ...]) -> None:
        pos, euler, goal_pos, goal_euler, pos_err, rot_err, dists = context
        tail = pos + goal_pos + pos_err + euler + goal_euler + rot_err
        self._write_obs_one(i, tail, "hand_qpos", "hand_qvel_dt")
        self._dists[i] = dists

    def _commit(self, rows: Rows, context: tuple[np.ndarray, ...]) -> None:
        pos, euler, goal_pos, goal_euler, pos_err, rot_err, dists = context
        blocks = self._hand_blocks(rows, "hand_qpos", "hand_qvel_dt")
        blocks += (pos, goal_pos, pos_err, euler, goal_euler, rot_err, self.act[rows])
        self._write_obs(rows, blocks)
        self._dists[rows] = dists

    def _episode_metrics(self) -> dict[str, np.ndarray]:
        return {"final_pos_dist": self.pos_dist.copy(), "final_rot_dist": self.rot_dist.copy()}
