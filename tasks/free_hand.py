"""Batched-env machinery shared by the object-free MyoHand tasks (``hand_pose``, ``hand_reach``).

Both tasks are MyoSuite ``arm/pose.py`` / ``arm/reach.py`` envs on the composed myo-sim hand
(:data:`curriculum_rl_tasks.myohand.COMPOSED`): no object, no contacts, timestep 0.002 s, frame
skip 10 (50 Hz control), 100-step episodes. They differ only in what the error vector is (target
joint angles - joint angles, or target fingertip positions - fingertip positions), in one extra
observation block (the fingertip positions of reach) and in their reward and failure terms, so
:class:`FreeHandEnv` does everything else once:

* the ``BatchedEnv`` protocol, episode bookkeeping and instability handling of
  :class:`~curriculum_rl_tasks.hand_env.HandTaskEnv` (Baoding's semantics);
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

import functools
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.rendering import RendererCache
from curriculum_rl.envs.rowops import any_true, column_stack, row_norm
from curriculum_rl_tasks import myohand, objects
from curriculum_rl_tasks.hand_env import (
    NJ,
    NU,
    OBSERVATIONS,
    PROPRIO_HEAD,
    HandEnvConfig,
    HandTaskEnv,
    Rows,
    obs_layout,
)

NTIP = len(myohand.TIP_SITES)
TARGET_SITE_SUFFIX = "_target"


@dataclass(frozen=True)
class FreeHandEnvConfig(HandEnvConfig):
    """Run-wide options of the object-free hand tasks (not changed by curriculum stages).

    See :class:`~curriculum_rl_tasks.hand_env.HandEnvConfig`; the hand build defaults to
    :data:`~curriculum_rl_tasks.myohand.COMPOSED`, MyoSuite's ``hand_pose`` recipe: myo-sim
    physics, no colliders, the forearm placed where MyoSuite puts it (the legacy world frame the
    reach boxes are in), myo-sim's thumb-CMC ranges and little-finger DIP axis (the pose targets
    assume them).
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


@dataclass(frozen=True)
class FreeHandScene:
    """A compiled object-free hand model and the indices the envs need.

    Attributes:
        model: the compiled model (shared read-only by all envs of a batch).
        tip_site: ``[5]`` ids of the fingertip sites (:data:`myohand.TIP_SITES` order).
        target_site: ``[5]`` ids of the world target sites (rendering only; never read).
        tip0: ``[5, 3]`` fingertip world positions at qpos0 (the open hand, MyoSuite's start).
        jnt_range: ``[23, 2]`` joint ranges.
    """

    model: mujoco.MjModel
    tip_site: np.ndarray
    target_site: np.ndarray
    tip0: np.ndarray
    jnt_range: np.ndarray


# Colours of the five target sites (MyoSuite's `hand_pose` recipe).
_TARGET_RGBA = (
    (0.8, 0.0, 0.0, 0.8), (0.0, 0.8, 0.0, 0.8), (0.0, 0.0, 0.8, 0.8),
    (0.8, 0.8, 0.0, 0.8), (0.8, 0.0, 0.8, 0.8),
)  # fmt: skip


def build_free_hand_spec(hand: myohand.HandOptions, timestep: float = 0.002) -> mujoco.MjSpec:
    """The hand plus one world target site per fingertip (``<tip>_target``, for rendering)."""
    spec = myohand.build_hand_spec(hand)
    spec.option.timestep = timestep
    for tip, rgba in zip(myohand.TIP_SITES, _TARGET_RGBA, strict=True):
        site = spec.worldbody.add_site()
        site.name = tip + TARGET_SITE_SUFFIX
        # Off the world origin: at pos 0 the compiler marks the site "same frame" as the world
        # body and kinematics would ignore later site_pos writes (MyoSuite uses this offset too).
        site.pos = [0.0, 0.0, 0.002]
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = [0.005, 0.005, 0.005]
        site.rgba = list(rgba)
    return spec


@functools.lru_cache(maxsize=8)
def compile_free_hand(hand: myohand.HandOptions, timestep: float = 0.002) -> FreeHandScene:
    """Compile :func:`build_free_hand_spec` once per build (cached: envs share it read-only)."""
    model = myohand.compile_spec(build_free_hand_spec(hand, timestep))
    if model.nq != NJ or model.nu != NU:
        raise RuntimeError(f"expected a 23-joint, 39-muscle hand, got nq={model.nq}, nu={model.nu}")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    tips = np.array([model.site(n).id for n in myohand.TIP_SITES])
    return FreeHandScene(
        model=model,
        tip_site=tips,
        target_site=np.array([model.site(n + TARGET_SITE_SUFFIX).id for n in myohand.TIP_SITES]),
        tip0=data.site_xpos[tips].copy(),
        jnt_range=model.jnt_range[:NJ].copy(),
    )


def scale(u: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``U(low, high)`` from ``U(0, 1)`` draws ``u`` (exact where ``low == high``)."""
    return np.where(low == high, low, low + (high - low) * u)


def score_terms(
    dist: np.ndarray, solved: np.ndarray, near: np.ndarray, far: np.ndarray, act_norm: np.ndarray
) -> np.ndarray:
    """``[..., 5]`` reward terms of both tasks, in their order: ``-dist``, bonus ``solved + near``,
    penalty ``-far``, ``-act_norm``, ``solved``."""
    bonus = solved + near.astype(np.float64)
    return column_stack(-dist, bonus, -far.astype(np.float64), -act_norm, solved)


class FreeHandEnv(HandTaskEnv):
    """``num_envs`` object-free MyoHand simulators stepped together (a ``BatchedEnv``).

    Subclasses set the class attributes and implement the hooks:

    * ``reward_terms`` (names, in the order of the weight vector), ``error_name`` /
      ``error_size`` (the error observation block), ``task_blocks`` (extra observation blocks
      placed before the error), ``needs_tips`` (fingertip positions gathered after each step),
      ``draw_size`` (uniform draws per reset), ``params_type``;
    * :meth:`_draw` (per-reset task draws; returns the start joint angles),
      :meth:`_error` (the error vectors of some envs), :meth:`_score` (terms, solved, failed),
      :meth:`_task_obs` (values of ``task_blocks``) and :meth:`_target_tips` (rendering).

    Args:
        num_envs: number of simulators.
        params: task parameters of the first episodes (see :meth:`set_params`).
        config: run-wide options (observation variant, action map, threads, hand build).
        seed: seed of the per-env random generators (see :meth:`seed`).
        scene: the compiled hand (see :func:`compile_free_hand`).
    """

    error_name = "error"
    error_size = 0
    task_blocks: tuple[tuple[str, int], ...] = ()
    needs_tips = False
    draw_size = 0
    split_step = True  # the post-step kinematics (fingertips) for free
    metric_names: tuple[str, ...] = ("solved_fraction", "error", "effort")

    def __init__(
        self, num_envs: int, params: Any, config: FreeHandEnvConfig, seed: int, scene: FreeHandScene
    ) -> None:
        self.scene = scene
        n = int(num_envs)
        self.error_norm = np.zeros(n)  # the last step's error norm
        self.tips = np.zeros((n, 3 * NTIP))
        self._tips3 = self.tips.reshape(n, NTIP, 3)  # a view, for np.take(out=...)
        self._tip_site = scene.tip_site
        self._scratch: mujoco.MjData | None = None
        self._setup(n, params, config, seed, scene.model, self.obs_layout(config.observation))
        self._site_xpos = [d.site_xpos for d in self.sim.datas]  # views, made once

    # ------------------------------------------------------------------------------ layout

    @classmethod
    def obs_layout(cls, observation: str = "joints") -> dict[str, slice]:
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

    def _score(
        self, sel: Rows, dist: np.ndarray, act_norm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(terms [n, T], solved [n], failed [n])`` of envs ``sel`` after a step."""
        raise NotImplementedError

    def _task_obs(self, rows: Rows) -> tuple[np.ndarray, ...]:
        """Values of ``task_blocks`` for envs ``rows``."""
        return ()

    def _target_tips(self, i: int) -> np.ndarray:
        """``[5, 3]`` world positions the target sites of env ``i`` show."""
        raise NotImplementedError

    # ---------------------------------------------------------------------------- internals

    def _reset_one(self, i: int, params: Any) -> None:
        # One draw of all uniforms in a fixed layout, whatever the params: the stream never
        # depends on branches (and one generator call is cheaper than many).
        u = self.rngs[i].random(self.draw_size)
        self.sim.reset_data(i)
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
            objects.read_muscles(m, d, self.muscle[i], after_step1=True)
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
