"""The batched-env machinery the MyoHand object tasks (``reorient``, ``pen``) share.

:class:`ObjectTaskEnv` implements the ``BatchedEnv`` protocol -- seeding, params applied at each
env's next reset, stepping on a :class:`~curriculum_rl.envs.mujoco_batch.MujocoBatch`, frozen done
envs, instability handling, reward as weights x terms, per-episode bookkeeping -- the way
Baoding's env does. A task subclass supplies the scene and four hooks:

* :meth:`~ObjectTaskEnv._start_episode`: the episode's draws from one vector of uniforms, model
  edits, and the start state in the env's ``MjData``;
* :meth:`~ObjectTaskEnv._evaluate`: reward terms, solved and dropped flags from the gathered
  post-step state (vectorised over envs), plus whatever the observation needs;
* :meth:`~ObjectTaskEnv._commit`: observation rows (and any previous-step quantities) of the
  envs whose step was good;
* :meth:`~ObjectTaskEnv._episode_metrics`: the task's metrics beyond the common ones.

Every step the workers copy ``qpos``, ``qvel`` and ``act`` of each stepped env (and, for the
``proprio`` observation, muscle length/velocity/force at the post-step state); the object tasks
compute their object's pose from its joints in closed form, so no ``mj_kinematics`` is needed.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.batched import EPISODE_LENGTH, EPISODE_RETURN, UNSTABLE, StepResult
from curriculum_rl.envs.mujoco_batch import MujocoBatch, muscle_ctrl, spawn_generators
from curriculum_rl_tasks import myohand, objects

NU = myohand.NUM_MUSCLES
NJ = myohand.NUM_JOINTS
# An episode counts as a success when it was solved on more than this many steps (MyoSuite's
# ``evaluate_success`` and die score: ``successful_steps=5``).
SUCCESS_MIN_STEPS = 5


def obs_layout(
    head: tuple[tuple[str, int], ...], tail: tuple[tuple[str, int], ...]
) -> dict[str, slice]:
    """Name -> slice of consecutive blocks ``head + tail``."""
    out, start = {}, 0
    for name, size in (*head, *tail):
        out[name] = slice(start, start + size)
        start += size
    return out


# Env rows: a slice (all envs) or an index array.
Rows = slice | np.ndarray
# What ObjectTaskEnv._evaluate returns: terms [n, T], solved [n], dropped [n], act_norm [n], and
# the per-env arrays the observation needs.
Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]

# The "proprio" observation's head: muscle lengths (m), velocities (m/s), forces (N).
PROPRIO_HEAD = (("muscle_length", NU), ("muscle_velocity", NU), ("muscle_force", NU))


class ObjectTaskEnv:
    """``num_envs`` hand-object simulators stepped together (see the module docstring).

    Subclasses set :attr:`reward_terms`, :attr:`metric_names`, :attr:`params_type`,
    :attr:`uniforms` (the length of the per-reset draw) and implement the hooks.

    Args:
        num_envs: number of simulators.
        params: task parameters of the first episodes (see :meth:`set_params`).
        config: run-wide options with ``observation``, ``action_mapping``, ``physics_threads``,
            ``frame_skip`` and ``episode_steps``.
        seed: seed of the per-env random generators (see :meth:`seed`).
        model: the compiled scene (shared by all envs until one edits its model).
        layouts: observation variant -> layout (name -> slice).
    """

    reward_terms: tuple[str, ...] = ()
    metric_names: tuple[str, ...] = ()
    params_type: type = object
    uniforms: int = 0
    has_conditions = False
    condition_names: tuple[str, ...] = ()

    def __init__(
        self,
        num_envs: int,
        params: Any,
        config: Any,
        seed: int,
        model: mujoco.MjModel,
        layouts: dict[str, dict[str, slice]],
    ) -> None:
        self.config = config
        self.sim = MujocoBatch(model, num_envs, config.physics_threads)
        self.num_envs = n = int(num_envs)
        self.action_size = NU
        self.layout = layouts[config.observation]
        self.observation_size = max(s.stop for s in self.layout.values())
        self.max_episode_steps = config.episode_steps
        self.frame_skip = config.frame_skip
        self.dt = config.frame_skip * model.opt.timestep
        self._proprio = config.observation == "proprio"
        self._pending = self._check_params(params)
        self.params: list[Any] = [self._pending] * n
        self.weights = np.zeros((n, len(self.reward_terms)))
        # Episode progress.
        self.counter = np.zeros(n, dtype=np.int64)
        self.episode_return = np.zeros(n)
        self.solved_steps = np.zeros(n)
        self.effort_sum = np.zeros(n)
        self.ep_unstable = np.zeros(n)
        self.terms = np.zeros((n, len(self.reward_terms)))  # the last step's reward terms
        # Envs start "not running": call reset() first (stepping them before is a no-op).
        self.done = np.ones(n, dtype=bool)
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        # Post-step buffers filled by the physics workers.
        self.qpos = np.zeros((n, model.nq))
        self.qvel = np.zeros((n, model.nv))
        self.act = np.zeros((n, model.na))
        self.muscle = np.zeros((n, 3, NU)) if self._proprio else None
        self.obs = np.zeros((n, self.observation_size), dtype=np.float32)
        self._ctrl = np.zeros((n, NU))
        self.seed(seed)

    # ----------------------------------------------------------------------------- protocol

    def seed(self, seed: int) -> None:
        """Re-seed: env ``i`` draws from ``SeedSequence(seed).spawn(N)[i]``."""
        self.rngs = spawn_generators(seed, self.num_envs)

    def set_params(self, params: Any) -> None:
        """Use ``params`` from each env's next :meth:`reset` on (never mid-episode)."""
        self._pending = self._check_params(params)

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes where ``mask`` is true (all if ``None``); return ``[N, obs]``."""
        idx = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        for i in idx:
            i = int(i)
            p = self._pending
            self.params[i] = p
            self.weights[i] = p.weights
            # One draw of all uniforms in a fixed layout, whatever the params: the stream never
            # depends on branches, and one generator call is far cheaper than many.
            self._start_episode(i, p, self.rngs[i].random(self.uniforms))
            self.counter[i] = 0
            self.episode_return[i] = 0.0
            self.solved_steps[i] = 0.0
            self.effort_sum[i] = 0.0
            self.ep_unstable[i] = 0.0
            self.terms[i] = 0.0
            self.done[i] = self.terminated[i] = self.truncated[i] = False
            self._gather(i, self.sim.models[i], self.sim.datas[i])
        if idx.size:
            *_, context = self._evaluate(idx)
            self._commit(idx, context)
        return self.obs.copy()

    def step(self, action: np.ndarray) -> StepResult:
        """Advance every running env by one control step (``frame_skip`` physics substeps)."""
        n = self.num_envs
        action = np.asarray(action, dtype=np.float64).reshape(n, NU)
        muscle_ctrl(action, self.config.action_mapping, out=self._ctrl)
        idx = np.flatnonzero(~self.done)
        reward = np.zeros(n, dtype=np.float32)
        if idx.size:
            unstable_all = self.sim.step(
                self._ctrl, self.frame_skip, idx, self._gather, check_finite=False
            )
            self.counter[idx] += 1
            reward[idx] = self._advance(idx, unstable_all[idx])
        episode = {
            EPISODE_RETURN: self.episode_return.copy(),
            EPISODE_LENGTH: self.counter.astype(np.float64),
            UNSTABLE: self.ep_unstable.copy(),
            "solved_fraction": self.solved_steps / self.max_episode_steps,
            "success": (self.solved_steps > SUCCESS_MIN_STEPS).astype(np.float64),
            "effort": self.effort_sum / np.maximum(self.counter, 1),
            **self._episode_metrics(),
        }
        return StepResult(
            self.obs.copy(), reward, self.terminated.copy(), self.truncated.copy(), episode
        )

    def close(self) -> None:
        """Stop the physics threads."""
        self.sim.close()

    # --------------------------------------------------------------------- recording helpers

    def _step_record_common(self) -> dict[str, np.ndarray]:
        out = {
            "qpos": self.qpos[:, :NJ].copy(),
            "qvel": self.qvel[:, :NJ].copy(),
            "ctrl": self._ctrl.copy(),
            "muscle_act": self.act.copy(),
        }
        for k, name in enumerate(self.reward_terms):
            out[f"reward/{name}"] = self.terms[:, k].copy()
        return out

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

    def _commit(self, rows: Rows, context: tuple[np.ndarray, ...]) -> None:
        """Write the observation rows ``rows`` (and previous-step state) from ``context``."""
        raise NotImplementedError

    def _episode_metrics(self) -> dict[str, np.ndarray]:
        """The task's metrics beyond ``solved_fraction``, ``success`` and ``effort``."""
        return {}

    # ---------------------------------------------------------------------------- internals

    def _check_params(self, params: Any) -> Any:
        if not isinstance(params, self.params_type):
            raise TypeError(
                f"{type(self).__name__} params must be {self.params_type.__name__}, "
                f"got {type(params).__name__}"
            )
        return params

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Post-physics (worker thread): copy what the observation needs."""
        if self._proprio:
            objects.read_muscles(m, d, self.muscle[i])
        self.qpos[i] = d.qpos
        self.qvel[i] = d.qvel
        self.act[i] = d.act

    def _write_hand(self, rows: Rows, joints: str, velocities: str | None) -> None:
        """The observation's hand block: joint angles (and velocities x dt) or muscle state.

        ``joints``/``velocities`` name the layout entries of the ``joints`` variant; their
        sizes say how many of the first hand joints they hold.
        """
        lay, obs = self.layout, self.obs
        if self._proprio:
            obs[rows, lay["muscle_length"]] = self.muscle[rows, 0]
            obs[rows, lay["muscle_velocity"]] = self.muscle[rows, 1]
            obs[rows, lay["muscle_force"]] = self.muscle[rows, 2]
            return
        s = lay[joints]
        obs[rows, s] = self.qpos[rows, : s.stop - s.start]
        if velocities is not None:
            s = lay[velocities]
            obs[rows, s] = self.qvel[rows, : s.stop - s.start] * self.dt

    def _advance(self, idx: np.ndarray, unstable: np.ndarray) -> np.ndarray:
        """Reward, termination, episode bookkeeping and observations of the stepped envs ``idx``."""
        # Plain slices when every env ran (the usual case): no fancy-index copies.
        sel = slice(None) if idx.size == self.num_envs else idx
        # A NaN or inf anywhere in a row makes its sum non-finite.
        unstable = unstable | ~np.isfinite(self.qpos[sel].sum(1) + self.qvel[sel].sum(1))
        terms, solved, dropped, act_norm, context = self._evaluate(sel)
        if unstable.any():  # an unstable step earns nothing (all terms 0)
            terms[unstable] = 0.0
            solved = solved & ~unstable
            act_norm[unstable] = 0.0
        reward = np.einsum("ij,ij->i", self.weights[sel], terms)
        self.terms[sel] = terms
        self.episode_return[sel] += reward
        self.solved_steps[sel] += solved
        self.effort_sum[sel] += act_norm
        terminated = dropped | unstable
        truncated = (self.counter[sel] >= self.max_episode_steps) & ~terminated
        self.terminated[sel] = terminated
        self.truncated[sel] = truncated
        self.done[sel] = terminated | truncated
        self.ep_unstable[sel] = unstable
        # Observations; an unstable env keeps its previous (finite) one.
        if unstable.any():
            good = ~unstable
            rows = np.arange(self.num_envs)[sel][good]
            self._commit(rows, tuple(c[good] for c in context))
        else:
            self._commit(sel, context)
        return reward
