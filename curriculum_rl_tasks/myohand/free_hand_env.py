"""Batched-env machinery shared by the object-free MyoHand tasks (``hand_pose``, ``hand_reach``).

Both tasks are MyoSuite ``arm/pose.py`` / ``arm/reach.py`` envs on the composed myo-sim hand
(:data:`~curriculum_rl_tasks.myohand.hand_spec.COMPOSED`, with its fingertip target sites:
:mod:`~curriculum_rl_tasks.myohand.free_hand_scene`): no object, no contacts, timestep 0.002 s,
frame skip 10 (50 Hz control), 100-step episodes. They differ only in what the error vector is
(target joint angles - joint angles, or target fingertip positions - fingertip positions), in one
extra observation block (the fingertip positions of reach) and in their reward and failure terms, so
:class:`FreeHandEnv` does everything else once:

* the ``BatchedEnv`` protocol, episode bookkeeping and instability handling of
  :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv` (Baoding's semantics);
* stepping ``frame_skip`` substeps per control step on the batch's thread pool with
  ``MujocoBatch``'s split step, so the post-step kinematics come for free (MyoSuite runs a whole
  ``mj_forward``); the post-step state (qpos, qvel, act, and the fingertips or muscle state the
  task needs besides) is copied out by the worker right after its physics;
* observation ``[head, hand_qvel_dt, *task blocks, error, act]`` (``head`` = the 23 joint angles,
  or with ``observation="proprio"`` the 39 muscle lengths, velocities and forces), float32;
* termination on the task's failure condition or a physics instability (the error then keeps
  its last finite value), truncation at ``episode_steps``;
* episode statistics ``solved_fraction``, the error norm of the last step (``<task>_error``) and
  ``effort``, plus ``episode_return``, ``episode_length`` and ``unstable``;
* the optional ``RecordableEnv`` hooks and the target sites for rendering.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.rendering import RendererCache
from curriculum_rl.envs.rowops import any_true, column_stack, row_norm
from curriculum_rl_tasks.myohand import muscles
from curriculum_rl_tasks.myohand.free_hand_scene import NTIP, FreeHandScene
from curriculum_rl_tasks.myohand.hand_env import (
    NJ,
    NU,
    OBSERVATIONS,
    PROPRIO_HEAD,
    HandEnvConfig,
    HandTaskEnv,
    Rows,
    obs_layout,
)


@dataclass(frozen=True)
class FreeHandEnvConfig(HandEnvConfig):
    """Run-wide options of the object-free hand tasks (not changed by curriculum stages).

    See :class:`~curriculum_rl_tasks.myohand.hand_env.HandEnvConfig`; the hand build defaults
    to :data:`~curriculum_rl_tasks.myohand.hand_spec.COMPOSED`, MyoSuite's ``hand_pose`` recipe:
    myo-sim physics, no colliders, the forearm placed where MyoSuite puts it (the legacy world
    frame the reach boxes are in), myo-sim's thumb-CMC ranges and little-finger DIP axis (the pose
    targets assume them).
    """

    # Physics substeps per control step (0.002 s each: 50 Hz control).
    frame_skip: int = 10
    # Control steps per episode (truncation).
    episode_steps: int = 100
    hand_inertia_floor: float | None = None
    hand_collision: str = "none"
    hand_skin_solimp: tuple[float, ...] | None = None
    hand_lunate_phantom_mass: bool = False
    hand_legacy_radius_inertia: bool = False
    hand_legacy_kinematics: bool = False


def score_terms(
    dist: np.ndarray, solved: np.ndarray, near: np.ndarray, far: np.ndarray, act_norm: np.ndarray
) -> np.ndarray:
    """``[..., 5]`` reward terms of both tasks, in their order: ``-dist``, bonus ``solved + near``,
    penalty ``-far``, ``-act_norm``, ``solved``."""
    bonus = solved + near.astype(np.float64)
    return column_stack(-dist, bonus, -far.astype(np.float64), -act_norm, solved)


class FreeHandEnv(HandTaskEnv):
    """``num_envs`` object-free MyoHand simulators stepped together (a ``BatchedEnv``; the
    arguments are :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s).

    Subclasses set the class attributes and implement the hooks:

    * what :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv` asks for (the scene: a
      :class:`~curriculum_rl_tasks.myohand.free_hand_scene.FreeHandScene`), ``error_name`` /
      ``error_size`` (the error observation block), ``task_blocks`` (extra observation blocks
      placed before the error), ``needs_tips`` (fingertip positions gathered after each step),
      ``draw_size`` (uniform draws per reset); the params have a ``weight_<term>`` field per
      reward term;
    * :meth:`_draw` (per-reset task draws: :attr:`target`, the thresholds through
      :meth:`_draw_thresholds`; returns the start joint angles), :meth:`_error` (the error
      vectors of some envs), :meth:`_far` (where the error counts as too far),
      :meth:`_task_obs` (values of ``task_blocks``) and :meth:`_target_tips` (rendering).

    A step is solved when the error norm is below the episode's threshold; it earns a bonus
    below the bonus threshold and the penalty (the episode ends) where :meth:`_far`.
    """

    error_name = "error"
    error_size = 0
    task_blocks: tuple[tuple[str, int], ...] = ()
    needs_tips = False
    draw_size = 0
    split_step = True  # the post-step kinematics (fingertips) for free
    metric_names: tuple[str, ...] = ("solved_fraction", "error", "effort")
    scene: FreeHandScene

    def _allocate(self) -> None:
        n, scene = self.num_envs, self.scene
        self.error_norm = np.zeros(n)  # the last step's error norm
        self.tips = np.zeros((n, 3 * NTIP))
        self._tips3 = self.tips.reshape(n, NTIP, 3)  # a view, for np.take(out=...)
        self._tip_site = scene.tip_site
        self._scratch: mujoco.MjData | None = None
        self._site_xpos = [d.site_xpos for d in self.sim.datas]  # views, made once
        self._rest = np.asarray(scene.model.qpos0[:NJ], dtype=np.float64)  # the open hand
        # Per-episode draws: what the error compares with, and the thresholds on its norm.
        self.target = np.zeros((n, self.error_size))
        self.threshold = np.zeros(n)
        self.bonus_threshold = np.zeros(n)
        self.far_threshold = np.zeros(n)

    # ------------------------------------------------------------------------------ layout

    @classmethod
    def observation_layout(cls, observation: str = "joints") -> dict[str, slice]:
        """Observation layout (name -> slice) of variant ``observation``."""
        if observation == "joints":
            head: tuple[tuple[str, int], ...] = (("hand_qpos", NJ),)
        elif observation == "proprio":
            head = PROPRIO_HEAD
        else:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        tail = (
            ("hand_qvel_dt", NJ), *cls.task_blocks, (cls.error_name, cls.error_size), ("act", NU)
        )  # fmt: skip
        return obs_layout(head, tail)

    # --------------------------------------------------------------- RecordableEnv (optional)

    def step_record(self) -> dict[str, np.ndarray]:
        """The last step's hand state, muscle excitations/activations (fingertip positions) and
        reward terms."""
        out = self._hand_record()
        if self.needs_tips:
            out["tip_pos"] = self.tips.copy()
        out.update(self._terms_record())
        return out

    # ------------------------------------------------------------------------------ render

    def sync_target_sites(self, i: int) -> mujoco.MjModel:
        """Write env ``i``'s targets into its model's five target sites (e.g. to render it).

        Stepping never reads these sites and the model may be shared with other envs, so call
        this right before rendering env ``i``.
        """
        model = self.sim.models[i]
        model.site_pos[self.scene.target_site] = self._target_tips(i)
        return model

    def _tips_at(self, i: int, qpos: np.ndarray) -> np.ndarray:
        """``[5, 3]`` fingertip world positions of env ``i``'s model at joint angles ``qpos``."""
        model = self.sim.models[i]
        if self._scratch is None:
            self._scratch = mujoco.MjData(model)
        self._scratch.qpos[:NJ] = qpos
        mujoco.mj_kinematics(model, self._scratch)
        return self._scratch.site_xpos[self._tip_site].copy()

    # --------------------------------------------------------------------------- task hooks

    def _draw(self, i: int, params: Any, u: np.ndarray) -> np.ndarray:
        """Store env ``i``'s episode draws (targets, thresholds) from ``params`` and the
        ``draw_size`` uniforms ``u``; return its start joint angles ``[23]``."""
        raise NotImplementedError

    def _error(self, sel: Rows) -> np.ndarray:
        """The error vectors (target - current) of envs ``sel`` from the gathered state."""
        raise NotImplementedError

    def _far(self, sel: Rows, dist: np.ndarray) -> np.ndarray:
        """Where the error norms ``dist`` of envs ``sel`` count as too far after a step."""
        return dist > self.far_threshold[sel]

    def _task_obs(self, rows: Rows) -> tuple[np.ndarray, ...]:
        """Values of ``task_blocks`` for envs ``rows``."""
        return ()

    def _target_tips(self, i: int) -> np.ndarray:
        """``[5, 3]`` world positions the target sites of env ``i`` show."""
        raise NotImplementedError

    # ---------------------------------------------------------------------------- internals

    def _draw_thresholds(
        self, i: int, threshold: float, bonus_factor: float, far_threshold: float
    ) -> None:
        """Env ``i``'s solved threshold, bonus threshold (``bonus_factor`` times it) and far
        threshold on the error norm."""
        self.threshold[i] = threshold
        self.bonus_threshold[i] = bonus_factor * threshold
        self.far_threshold[i] = far_threshold

    def _score(
        self, sel: Rows, dist: np.ndarray, act_norm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(terms [n, T], solved [n], failed [n])`` of envs ``sel`` after a step."""
        solved = dist < self.threshold[sel]
        far = self._far(sel, dist)
        near = dist < self.bonus_threshold[sel]
        return score_terms(dist, solved, near, far, act_norm), solved, far

    def _build_constants(self, params: Any) -> np.ndarray:
        weights = [getattr(params, f"weight_{t}") for t in self.reward_terms]
        return np.array(weights, dtype=np.float64)

    def _reset_one(self, i: int, params: Any) -> None:
        # One draw of all uniforms in a fixed layout, whatever the params: the stream never
        # depends on branches (and one generator call is cheaper than many).
        u = self.rngs[i].random(self.draw_size)
        self.sim.reset_data(i)
        self.weights[i] = self._params_constants(params)
        self.sim.datas[i].qpos[:NJ] = self._draw(i, params, u)
        self._capture(i)
        self.error_norm[i] = row_norm(self._error(np.array([i])))[0]

    def _reset_obs(self, idx: Rows) -> None:
        self._write_task_obs(idx, self._error(idx))

    def _gathers(self) -> bool:
        return self._proprio or self.needs_tips

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Copy the muscle state or fingertips out of env ``i``'s data (after ``mj_step1``)."""
        if self._proprio:
            # Forces with the step's controls (mj_step2 recomputes them with the next ones).
            muscles.read_muscles(m, d, self.muscle[i], after_step1=True)
        if self.needs_tips:
            np.take(self._site_xpos[i], self._tip_site, axis=0, out=self._tips3[i])

    def _advance(self, sel: Rows, unstable: np.ndarray) -> np.ndarray:
        err = self._error(sel)
        dist = row_norm(err)
        act_norm = self._act_norm(sel)
        terms, solved, failed = self._score(sel, dist, act_norm)
        if any_true(unstable):  # an unstable step earns nothing (all terms 0)
            terms[unstable] = 0.0
            act_norm = np.where(unstable, 0.0, act_norm)
            dist = np.where(unstable, self.error_norm[sel], dist)  # keep the last finite error
            solved = solved & ~unstable
        reward = self._finish_step(sel, terms, solved, act_norm, failed, unstable)
        self.error_norm[sel] = dist
        good, rows = self._stable_rows(sel, unstable)
        self._write_task_obs(rows, err[good])
        return reward

    def _episode_stats(self) -> dict[str, np.ndarray]:
        return {self.metric_names[1]: self.error_norm.copy(), "effort": self._effort()}

    def _write_task_obs(self, rows: Rows, err: np.ndarray) -> None:
        """Observation rows of envs ``rows`` from the gathered state and their errors."""
        blocks = self._hand_blocks(rows, "hand_qpos", None)
        blocks.append(self.qvel[rows] * self.dt)
        blocks += self._task_obs(rows)
        blocks += (err, self.act[rows])
        self._write_obs(rows, blocks)


_RENDERERS = RendererCache()


def render_env(env: FreeHandEnv, index: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB frame of env ``index`` with its five targets drawn (needs an OpenGL backend, e.g.
    ``MUJOCO_GL=osmesa``)."""
    model = env.sync_target_sites(index)
    data = env.sim.datas[index]
    renderer = _RENDERERS.get(model, width, height)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    mujoco.mj_kinematics(model, data)
    camera.lookat[:] = data.site_xpos[env.scene.tip_site].mean(axis=0)
    camera.distance, camera.elevation, camera.azimuth = 0.3, -25.0, 180.0
    renderer.update_scene(data, camera)
    return renderer.render().copy()
