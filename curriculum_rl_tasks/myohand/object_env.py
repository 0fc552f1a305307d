"""The batched-env machinery the MyoHand object tasks (``reorient``, ``pen``) share.

:class:`ObjectTaskEnv` is a :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv` (seeding,
params applied at each env's next reset, frozen done envs, instability handling, reward as weights x
terms, per-episode bookkeeping, all as in Baoding) for one rigid object on six joints. A task
subclass supplies the scene and four hooks:

* :meth:`~ObjectTaskEnv._start_episode`: the episode's draws from one vector of uniforms
  (:meth:`~ObjectTaskEnv._draw_rsi` draws the reference-state start), model edits, and the start
  state in the env's ``MjData`` (:meth:`~ObjectTaskEnv._reset_to_start`, which places an RSI
  start clear of the hand);
* :meth:`~ObjectTaskEnv._evaluate`: reward terms, solved and dropped flags from the gathered
  post-step state (vectorised over envs), plus whatever the observation needs;
* :meth:`~ObjectTaskEnv._commit`: observation rows (and any previous-step quantities) of the
  envs whose step was good (optionally :meth:`~ObjectTaskEnv._observe`: the observation's part
  of :meth:`~ObjectTaskEnv._evaluate` alone, which resets use);
* :meth:`~ObjectTaskEnv._episode_metrics`: the task's metrics beyond the common ones.

A task may also give the one-env step (``gymnasium.make`` of one env) a path on Python floats,
where numpy's per-call cost on a handful of values outweighs the arithmetic: set
:attr:`~ObjectTaskEnv.one_env_floats` and implement :meth:`~ObjectTaskEnv._observe_one`,
:meth:`~ObjectTaskEnv._evaluate_one` and :meth:`~ObjectTaskEnv._commit_one`, the same numbers
as the array hooks' bit for bit (``tests/tasks/test_single_env_path.py`` compares them).

Every step the batch captures ``qpos``, ``qvel`` and ``act`` of each stepped env (for the
``proprio`` observation the workers also read muscle length, velocity and force at the post-step
state); the object tasks compute their object's pose from its joints in closed form, so no
``mj_kinematics`` is needed.

Also here: :class:`ObjectEnvConfig` (the run-wide options, with the object's hinge armature),
:class:`ObjectParams` (what the tasks' params classes share) and :func:`render_object_env`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.rendering import RendererCache
from curriculum_rl.envs.rowops import any_true
from curriculum_rl_tasks.myohand import muscles
from curriculum_rl_tasks.myohand.clearance import lift_clear_of_hand
from curriculum_rl_tasks.myohand.draws import scale
from curriculum_rl_tasks.myohand.hand_env import NJ, HandEnvConfig, HandTaskEnv, Rows
from curriculum_rl_tasks.myohand.object_scene import ObjectScene, start_qpos
from curriculum_rl_tasks.myohand.rotations import mat_to_quat, slerp

# The largest gap (m) an RSI start needs from the hand (less where the default start is closer).
RSI_CLEARANCE = 0.001
# An episode counts as a success when it was solved on more than this many steps (MyoSuite's
# ``evaluate_success`` and die score: ``successful_steps=5``).
SUCCESS_MIN_STEPS = 5

# What ObjectTaskEnv._evaluate returns: terms [n, T], solved [n], dropped [n], act_norm [n], and
# the per-env arrays the observation needs.
Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]
# What ObjectTaskEnv._evaluate_one returns for one env, on Python scalars: terms (a list in the
# order of the reward terms), solved, dropped, act_norm, and what _commit_one needs.
EvaluationOne = tuple[list[float], bool, bool, float, tuple[Any, ...]]


@dataclass(frozen=True)
class ObjectEnvConfig(HandEnvConfig):
    """Run-wide options of the object tasks: those of
    :class:`~curriculum_rl_tasks.myohand.hand_env.HandEnvConfig` and the object's hinge armature."""

    # Armature (kg m^2) of the object's three hinges (MyoSuite: 0). They are Euler angles: at
    # gimbal lock their mass matrix is singular, the outer angles' rates blow up (1e6 rad/s) and
    # the physics can go unstable; 1e-6 (1% of the smallest object inertia, 1e-4) keeps it
    # regular. The object's dynamics change by about that 1%.
    object_hinge_armature: float = 1e-6

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.object_hinge_armature < 0.0:
            raise ValueError(
                f"object_hinge_armature must be >= 0, got {self.object_hinge_armature}"
            )


class ObjectParams:
    """Mixin of the object tasks' params dataclasses: reward weights by name, shared checks.

    A subclass sets ``reward_terms`` (a plain class attribute, not a field) and has the fields
    ``weight_<term>`` for each, ``rsi_probability``, ``rsi_distance`` and ``drop_threshold``.
    """

    reward_terms: tuple[str, ...] = ()
    rsi_probability: float
    rsi_distance: tuple[float, float]
    drop_threshold: float

    @property
    def weights(self) -> tuple[float, ...]:
        """The reward weights in ``reward_terms`` order."""
        return tuple(getattr(self, f"weight_{t}") for t in self.reward_terms)

    def _check_ranges_and_rsi(self, ranges: tuple[str, ...]) -> None:
        """``(min, max)`` ranges with min <= max; RSI probability and distances in [0, 1]."""
        for name in ranges:
            r = getattr(self, name)
            if len(r) != 2 or not r[0] <= r[1]:
                raise ValueError(f"{name} must be a (min, max) range with min <= max: {r!r}")
        if not 0.0 <= self.rsi_probability <= 1.0:
            raise ValueError(f"rsi_probability must be in [0, 1], got {self.rsi_probability}")
        if not 0.0 <= self.rsi_distance[0] <= self.rsi_distance[1] <= 1.0:
            raise ValueError(f"rsi_distance must lie in [0, 1], got {self.rsi_distance!r}")


class ObjectTaskEnv(HandTaskEnv):
    """``num_envs`` hand-object simulators stepped together (see the module docstring; the
    arguments are :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s).

    Subclasses set what :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv` asks for and
    :attr:`uniforms` (the length of the per-reset draw), build an
    :class:`~curriculum_rl_tasks.myohand.object_scene.ObjectScene` and implement the hooks.

    Every object task draws per episode a goal orientation (:attr:`goal_euler`, its Euler
    angles), whether it starts by RSI (:attr:`rsi`), how far back from the goal
    (:attr:`rsi_distance`), the lift that start needed (:attr:`start_lift`) and its drop
    threshold (:attr:`drop_threshold`).
    """

    uniforms: int = 0
    condition_names: tuple[str, ...] = ()
    scene: ObjectScene
    # Whether the task implements the one-env hooks _observe_one, _evaluate_one, _commit_one.
    one_env_floats = False

    def _allocate(self) -> None:
        n, scene = self.num_envs, self.scene
        self._frame = scene.frame
        self._obj_q = slice(scene.qpos_adr, scene.qpos_adr + 6)
        self._obj_v = slice(scene.qvel_adr, scene.qvel_adr + 6)
        self.goal_euler = np.zeros((n, 3))
        self.rsi = np.zeros(n, dtype=bool)
        self.rsi_distance = np.ones(n)
        self.start_lift = np.zeros(n)
        self.drop_threshold = np.zeros(n)

    # -------------------------------------------------------------------------- task hooks

    def _start_episode(self, i: int, params: Any, u: np.ndarray) -> None:
        """Draw env ``i``'s episode from uniforms ``u``; set its start state (reset its data)."""
        raise NotImplementedError

    def _evaluate(self, sel: Rows) -> Evaluation:
        """``(terms [n, T], solved, dropped, act_norm, context)`` of envs ``sel``.

        ``context`` is a tuple of per-env arrays (first axis = the envs of ``sel``) that
        :meth:`_commit` needs to write the observation.
        """
        raise NotImplementedError

    def _observe(self, sel: Rows) -> tuple[np.ndarray, ...]:
        """The ``context`` of envs ``sel`` alone (what a reset's observation needs); by default
        from :meth:`_evaluate`, which a task may spare that way."""
        return self._evaluate(sel)[-1]

    def _commit(self, rows: Rows, context: tuple[np.ndarray, ...]) -> None:
        """Write the observation rows ``rows`` (and previous-step state) from ``context``."""
        raise NotImplementedError

    def _episode_metrics(self) -> dict[str, np.ndarray]:
        """The task's metrics beyond ``solved_fraction``, ``success`` and ``effort``."""
        return {}

    def _observe_one(self, i: int) -> tuple[Any, ...]:
        """:meth:`_observe` of the one env ``i``, on Python floats (with
        :attr:`one_env_floats`)."""
        raise NotImplementedError

    def _evaluate_one(self, i: int) -> EvaluationOne:
        """:meth:`_evaluate` of the one env ``i``, on Python scalars (with
        :attr:`one_env_floats`)."""
        raise NotImplementedError

    def _commit_one(self, i: int, context: tuple[Any, ...]) -> None:
        """:meth:`_commit` of the one env ``i`` from :meth:`_observe_one`'s context (with
        :attr:`one_env_floats`)."""
        raise NotImplementedError

    def _object_joints_one(self, i: int) -> list[float]:
        """Env ``i``'s six object joint values from the gathered state, as Python floats."""
        return self.qpos[i, self._obj_q].tolist()

    # ---------------------------------------------------------------------------- internals

    def _draw_rsi(self, i: int, params: ObjectParams, u: np.ndarray) -> None:
        """Env ``i``'s RSI draw from two uniforms ``u``: whether it starts by RSI (P =
        ``rsi_probability``) and, if so, how far back from the goal (``U(rsi_distance)``)."""
        rsi = bool(u[0] < params.rsi_probability)
        self.rsi[i] = rsi
        self.rsi_distance[i] = float(scale(u[1], params.rsi_distance)) if rsi else 1.0

    def _reset_to_start(
        self,
        i: int,
        goal_rot: np.ndarray,
        on_goal_pos: np.ndarray,
        goal_display_pos: np.ndarray | None = None,
    ) -> None:
        """Reset env ``i``'s data to the start: the hand open, palm up; the goal display turned
        to ``goal_rot`` (and moved to ``goal_display_pos``); the object at its default pose or,
        for an RSI start, :attr:`rsi_distance` of the way from the goal (``on_goal_pos``,
        ``goal_rot``) back to it -- position linearly, orientation by slerp -- then raised until
        it is :data:`RSI_CLEARANCE` from the hand, or as far as at the default start if that is
        less (:attr:`start_lift`)."""
        m, d = self.sim.models[i], self.sim.datas[i]
        self.sim.reset_data(i)
        d.qpos[:NJ] = start_qpos()
        scene, frame = self.scene, self._frame
        if goal_display_pos is not None:
            d.mocap_pos[scene.target_mocap] = goal_display_pos
        d.mocap_quat[scene.target_mocap] = mat_to_quat(goal_rot)
        self.start_lift[i] = 0.0
        if not self.rsi[i]:
            return
        distance = self.rsi_distance[i]
        pos = on_goal_pos + distance * (frame.pos - on_goal_pos)
        rot = slerp(goal_rot, frame.rot, distance)
        d.qpos[scene.qpos_adr : scene.qpos_adr + 6] = frame.joints_for(pos, rot)
        mujoco.mj_kinematics(m, d)
        self.start_lift[i] = lift_clear_of_hand(
            m,
            d,
            scene.qpos_adr,
            frame,
            scene.geoms,
            scene.hand_geoms,
            min(RSI_CLEARANCE, scene.start_gap),
        )

    def _rsi_record(self) -> dict[str, np.ndarray]:
        """The running episodes' RSI draws, for :meth:`episode_record`."""
        return {
            "rsi": self.rsi.astype(np.float64),
            "rsi_distance": self.rsi_distance.copy(),
            "start_lift": self.start_lift.copy(),
        }

    def _reset_one(self, i: int, params: Any) -> None:
        self.weights[i] = self._params_constants(params)
        self.drop_threshold[i] = params.drop_threshold
        # One draw of all uniforms in a fixed layout, whatever the params: the stream never
        # depends on branches, and one generator call is far cheaper than many.
        self._start_episode(i, params, self.rngs[i].random(self.uniforms))
        self._capture(i)

    def _build_constants(self, params: Any) -> np.ndarray:
        return np.array(params.weights, dtype=np.float64)  # the reward weights

    def _reset_obs(self, idx: Rows) -> None:
        if type(idx) is int and self.one_env_floats:
            self._commit_one(idx, self._observe_one(idx))
        else:
            self._commit(idx, self._observe(idx))

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Post-physics (worker thread, ``proprio`` only): the muscle state."""
        if self._proprio:
            muscles.read_muscles(m, d, self.muscle[i])

    def _advance(self, sel: Rows, unstable: np.ndarray) -> np.ndarray:
        if type(sel) is int and self.one_env_floats:
            return self._advance_one(sel, bool(unstable))
        terms, solved, dropped, act_norm, context = self._evaluate(sel)
        if any_true(unstable):  # an unstable step earns nothing (all terms 0)
            terms[unstable] = 0.0
            solved = solved & ~unstable
            act_norm = np.where(unstable, 0.0, act_norm)
        reward = self._finish_step(sel, terms, solved, act_norm, dropped, unstable)
        good, rows = self._stable_rows(sel, unstable)
        self._commit(rows, context if isinstance(good, slice) else tuple(c[good] for c in context))
        return reward

    def _advance_one(self, i: int, unstable: bool) -> float:
        """:meth:`_advance` of the one env ``i`` through the ``_one`` hooks."""
        terms, solved, dropped, act_norm, context = self._evaluate_one(i)
        if unstable:  # an unstable step earns nothing (all terms 0)
            terms = [0.0] * len(terms)
            solved, act_norm = False, 0.0
        reward = self._finish_step_one(i, terms, solved, act_norm, dropped, unstable)
        if not unstable:  # an unstable env keeps its previous (finite) observation
            self._commit_one(i, context)
        return reward

    def _episode_stats(self) -> dict[str, np.ndarray]:
        return {
            "success": (self.solved_steps > SUCCESS_MIN_STEPS).astype(np.float64),
            "effort": self._effort(),
            **self._episode_metrics(),
        }


_RENDERERS = RendererCache()


def render_object_env(
    env: ObjectTaskEnv,
    index: int,
    width: int,
    height: int,
    distance: float,
    elevation: float,
) -> np.ndarray:
    """An RGB frame of env ``index`` looking at the middle of the object and its goal display
    (needs an OpenGL backend, e.g. ``MUJOCO_GL=osmesa``).

    The goal is the env's mocap body, set at every reset, so nothing needs syncing first.
    """
    model, data = env.sim.models[index], env.sim.datas[index]
    renderer = _RENDERERS.get(model, width, height)
    mujoco.mj_kinematics(model, data)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    obj = data.xpos[env.scene.body]
    goal = data.xpos[env.scene.target_body]
    camera.lookat[:] = 0.5 * (obj + goal)
    camera.distance, camera.elevation, camera.azimuth = distance, elevation, 90.0
    renderer.update_scene(data, camera)
    return renderer.render().copy()
