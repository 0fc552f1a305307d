"""The batched-env machinery the MyoHand object tasks (``reorient``, ``pen``) share.

:class:`ObjectTaskEnv` is a :class:`~curriculum_rl_tasks.hand_env.HandTaskEnv` (seeding, params
applied at each env's next reset, frozen done envs, instability handling, reward as weights x
terms, per-episode bookkeeping, all as in Baoding) for one rigid object on six joints. A task
subclass supplies the scene and four hooks:

* :meth:`~ObjectTaskEnv._start_episode`: the episode's draws from one vector of uniforms, model
  edits, and the start state in the env's ``MjData`` (:meth:`~ObjectTaskEnv._place_rsi_start`
  places a reference-state start clear of the hand);
* :meth:`~ObjectTaskEnv._evaluate`: reward terms, solved and dropped flags from the gathered
  post-step state (vectorised over envs), plus whatever the observation needs;
* :meth:`~ObjectTaskEnv._commit`: observation rows (and any previous-step quantities) of the
  envs whose step was good (optionally :meth:`~ObjectTaskEnv._observe`: the observation's part
  of :meth:`~ObjectTaskEnv._evaluate` alone, which resets use);
* :meth:`~ObjectTaskEnv._episode_metrics`: the task's metrics beyond the common ones.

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
from curriculum_rl_tasks import objects
from curriculum_rl_tasks.hand_env import PROPRIO_HEAD as PROPRIO_HEAD
from curriculum_rl_tasks.hand_env import HandEnvConfig, HandTaskEnv, Rows
from curriculum_rl_tasks.hand_env import obs_layout as obs_layout

# An episode counts as a success when it was solved on more than this many steps (MyoSuite's
# ``evaluate_success`` and die score: ``successful_steps=5``).
SUCCESS_MIN_STEPS = 5

# What ObjectTaskEnv._evaluate returns: terms [n, T], solved [n], dropped [n], act_norm [n], and
# the per-env arrays the observation needs.
Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]


@dataclass(frozen=True)
class ObjectEnvConfig(HandEnvConfig):
    """Run-wide options of the object tasks: those of
    :class:`~curriculum_rl_tasks.hand_env.HandEnvConfig` and the object's hinge armature."""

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
    ``weight_<term>`` for each, ``rsi_probability`` and ``rsi_distance``.
    """

    reward_terms: tuple[str, ...] = ()
    rsi_probability: float
    rsi_distance: tuple[float, float]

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
    """``num_envs`` hand-object simulators stepped together (see the module docstring).

    Subclasses set :attr:`reward_terms`, :attr:`metric_names`, :attr:`params_type`,
    :attr:`uniforms` (the length of the per-reset draw), ``scene`` (with ``frame``, ``qpos_adr``,
    ``geoms``, ``hand_geoms`` and ``start_gap``) and implement the hooks.

    Args:
        num_envs: number of simulators.
        params: task parameters of the first episodes (see :meth:`set_params`).
        config: run-wide options.
        seed: seed of the per-env random generators (see :meth:`seed`).
        model: the compiled scene (shared by all envs until one edits its model).
        layouts: observation variant -> layout (name -> slice).
    """

    uniforms: int = 0
    condition_names: tuple[str, ...] = ()
    scene: Any

    def __init__(
        self,
        num_envs: int,
        params: Any,
        config: ObjectEnvConfig,
        seed: int,
        model: mujoco.MjModel,
        layouts: dict[str, dict[str, slice]],
    ) -> None:
        self._setup(num_envs, params, config, seed, model, layouts[config.observation])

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

    # ---------------------------------------------------------------------------- internals

    def _place_rsi_start(
        self,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        pos: np.ndarray,
        rot: np.ndarray,
        clearance: float,
    ) -> float:
        """Put the object at ``pos`` / ``rot`` and raise it until it is ``clearance`` from the
        hand, or as far as it is at the default start if that is less; return the lift (m)."""
        scene = self.scene
        d.qpos[scene.qpos_adr : scene.qpos_adr + 6] = scene.frame.joints_for(pos, rot)
        mujoco.mj_kinematics(m, d)
        return objects.lift_clear_of_hand(
            m,
            d,
            scene.qpos_adr,
            scene.frame,
            scene.geoms,
            scene.hand_geoms,
            min(clearance, scene.start_gap),
        )

    def _reset_one(self, i: int, params: Any) -> None:
        self.weights[i] = self._params_constants(params)
        # One draw of all uniforms in a fixed layout, whatever the params: the stream never
        # depends on branches, and one generator call is far cheaper than many.
        self._start_episode(i, params, self.rngs[i].random(self.uniforms))
        self._capture(i)

    def _build_constants(self, params: Any) -> np.ndarray:
        return np.array(params.weights, dtype=np.float64)  # the reward weights

    def _reset_obs(self, idx: Rows) -> None:
        self._commit(idx, self._observe(idx))

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Post-physics (worker thread, ``proprio`` only): the muscle state."""
        if self._proprio:
            objects.read_muscles(m, d, self.muscle[i])

    def _advance(self, sel: Rows, unstable: np.ndarray) -> np.ndarray:
        terms, solved, dropped, act_norm, context = self._evaluate(sel)
        if any_true(unstable):  # an unstable step earns nothing (all terms 0)
            terms[unstable] = 0.0
            solved = solved & ~unstable
            act_norm = np.where(unstable, 0.0, act_norm)
        reward = self._finish_step(sel, terms, solved, act_norm, dropped, unstable)
        good, rows = self._stable_rows(sel, unstable)
        self._commit(rows, context if isinstance(good, slice) else tuple(c[good] for c in context))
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
