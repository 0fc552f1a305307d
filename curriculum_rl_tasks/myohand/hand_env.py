"""What every batched MyoHand task env shares: its run-wide config and its ``BatchedEnv`` skeleton.

:class:`HandEnvConfig` holds the run-wide options of all hand tasks -- observation variant,
action map, physics threads, frame skip, episode length -- and the flat ``hand_*`` fields of the
hand build (:class:`~curriculum_rl_tasks.myohand.hand_spec.HandOptions`, see
:attr:`HandEnvConfig.hand`).
Flat fields keep command-line overrides short (``task.env.hand_collision=palm``); each task
subclasses it and redeclares the fields whose defaults differ.

:class:`HandTaskEnv` implements the ``BatchedEnv`` protocol the way Baoding defined it for all
hand tasks:

* ``N`` simulators in a :class:`~curriculum_rl.envs.mujoco_batch.MujocoBatch`; env ``i`` draws
  from ``SeedSequence(seed).spawn(N)[i]`` (:meth:`HandTaskEnv.seed`);
* ``set_params`` applies at each env's next :meth:`~HandTaskEnv.reset`, never mid-episode; call
  ``reset`` before the first step;
* ``step`` maps actions to muscle excitations, advances every running env ``frame_skip``
  substeps and hands the post-step state to the task's ``_advance``; an env whose episode ended
  is not stepped again until it is reset (same observation, zero reward, same flags and
  statistics); :meth:`~HandTaskEnv.step_in_place` does the same without building the
  ``StepResult`` (the gymnasium view of one env uses it);
* reward ``sum_k w_k r_k``, per-env weights from the episode's params; an unstable step (MuJoCo
  warning or non-finite state) earns nothing, ends the episode with ``terminated`` and
  ``unstable = 1`` and keeps the last finite observation (:meth:`~HandTaskEnv._stable_rows`);
* episode statistics ``episode_return``, ``episode_length``, ``unstable`` and
  ``solved_fraction`` = solved steps / ``episode_steps`` (steps an early termination cuts off
  count as unsolved: the paper's Equation 1), then the task's own (:meth:`_episode_stats`);
  ``effort`` is the mean over the episode's steps of ``||act|| / 39`` (:meth:`_effort`).

A task supplies the scene (:meth:`~HandTaskEnv._build_scene`), its per-env state
(:meth:`~HandTaskEnv._allocate`) and the hooks :meth:`~HandTaskEnv._reset_one`,
:meth:`~HandTaskEnv._reset_obs`, :meth:`~HandTaskEnv._gather`, :meth:`~HandTaskEnv._advance`
and :meth:`~HandTaskEnv._episode_stats` (and :meth:`~HandTaskEnv._physics` where stepping is
not a plain ``mj_step``).

The per-step hooks get their envs as :data:`Rows`: a slice (every env of a batch), an index
array (some envs), or, for a one-env batch, the index ``0``, so that the env's quantities are
numpy scalars and its rows 1-D views (numpy spends several times less on those than on one-row
arrays; at one env that is most of the step besides the physics). The same code serves all
three: blocks are taken along the last axes (``x[..., k]``, :mod:`curriculum_rl.envs.rowops`'
last-axis reductions), never by the env axis, and results are written back by indexing with the
rows (``a[sel] = v``), never through a view of ``a[sel]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from curriculum_rl.envs.batched import EPISODE_LENGTH, EPISODE_RETURN, UNSTABLE, StepResult
from curriculum_rl.envs.mujoco_batch import (
    MUSCLE_ACTION_MAPPINGS,
    MujocoBatch,
    muscle_ctrl,
    spawn_generators,
)
from curriculum_rl.envs.rowops import any_true, row_dot, row_norm
from curriculum_rl_tasks.myohand import hand_spec

NU = hand_spec.NUM_MUSCLES
NJ = hand_spec.NUM_JOINTS
OBSERVATIONS = ("joints", "proprio")
# The "proprio" observation's head: muscle lengths (m), velocities (m/s), forces (N, negative =
# pulling) at the post-step state, in place of the hand's joint angles (and velocities).
PROPRIO_HEAD = (("muscle_length", NU), ("muscle_velocity", NU), ("muscle_force", NU))

# Env rows: a slice (all envs), an index array, or the index of the only env (see
# HandTaskEnv.step_in_place).
Rows = slice | np.ndarray | int


def obs_layout(
    head: tuple[tuple[str, int], ...], tail: tuple[tuple[str, int], ...]
) -> dict[str, slice]:
    """Name -> slice of consecutive blocks ``head + tail``."""
    out, start = {}, 0
    for name, size in (*head, *tail):
        out[name] = slice(start, start + size)
        start += size
    return out


def _either(options: tuple[str, ...]) -> str:
    """``'a', 'b' or 'c'``."""
    names = [repr(o) for o in options]
    return " or ".join([", ".join(names[:-1]), names[-1]]) if len(names) > 1 else names[0]


@dataclass(frozen=True)
class HandEnvConfig:
    """Run-wide options of a MyoHand task env (not changed by curriculum stages).

    The defaults are MyoSuite's legacy hand physics on myo-sim's model; tasks redeclare the
    fields whose defaults differ (always ``frame_skip`` and ``episode_steps``).
    """

    # "joints" (the task's MyoSuite layout) or "proprio" (the hand's joint angles replaced by
    # the 39 muscle lengths, velocities and forces at the post-step state).
    observation: str = "joints"
    # "sigmoid" (MyoSuite: 1/(1+exp(-5(a-0.5)))) or "linear" ((a+1)/2) muscle excitation map.
    action_mapping: str = "sigmoid"
    # Threads stepping the physics of the batch (mj_step releases the GIL).
    physics_threads: int = 1
    # Physics substeps per control step.
    frame_skip: int = 10
    # Control steps per episode (truncation).
    episode_steps: int = 100
    # The hand build (curriculum_rl_tasks.myohand.hand_spec.HandOptions; these defaults:
    # MyoSuite's legacy hand physics on myo-sim's model). Inertia floor (kg m^2) of every body,
    # None = myo-sim's.
    hand_inertia_floor: float | None = 1e-4
    # "legacy" (MyoSuite's skin set, self-collision), "myosim" (as built), "palm" (palm skins)
    # or "none" (no colliders).
    hand_collision: str = "legacy"
    # solimp of the hand's collision geoms; None keeps myo-sim's.
    hand_skin_solimp: tuple[float, ...] | None = hand_spec.LEGACY_SKIN_SOLIMP
    # Restore the legacy lunate mass (~14.2 g of pruned wrap geometry).
    hand_lunate_phantom_mass: bool = True
    # Place the forearm where MyoSuite's legacy hand is (palm tilt, absolute heights).
    hand_legacy_placement: bool = True
    # Legacy radius inertia instead of myo-sim's 1e-3 floor.
    hand_legacy_radius_inertia: bool = True
    # Legacy thumb-CMC ranges and little-finger DIP axis.
    hand_legacy_kinematics: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.hand_skin_solimp, list):  # from YAML / OmegaConf
            object.__setattr__(self, "hand_skin_solimp", tuple(self.hand_skin_solimp))
        if self.hand_collision not in hand_spec.COLLISION_MODES:
            raise ValueError(
                f"hand_collision must be one of {hand_spec.COLLISION_MODES}, "
                f"got {self.hand_collision!r}"
            )
        if self.observation not in OBSERVATIONS:
            raise ValueError(
                f"observation must be {_either(OBSERVATIONS)}, got {self.observation!r}"
            )
        if self.action_mapping not in MUSCLE_ACTION_MAPPINGS:
            raise ValueError(
                f"action_mapping must be {_either(MUSCLE_ACTION_MAPPINGS)}, "
                f"got {self.action_mapping!r}"
            )
        if self.physics_threads < 1 or self.frame_skip < 1 or self.episode_steps < 1:
            raise ValueError("physics_threads, frame_skip and episode_steps must be >= 1")

    @property
    def hand(self) -> hand_spec.HandOptions:
        """The :class:`~curriculum_rl_tasks.myohand.hand_spec.HandOptions` these fields describe."""
        return hand_spec.HandOptions(
            inertia_floor=self.hand_inertia_floor,
            collision=self.hand_collision,
            skin_solimp=self.hand_skin_solimp,  # type: ignore[arg-type]
            lunate_phantom_mass=self.hand_lunate_phantom_mass,
            legacy_placement=self.hand_legacy_placement,
            legacy_radius_inertia=self.hand_legacy_radius_inertia,
            legacy_kinematics=self.hand_legacy_kinematics,
        )


def hand_run_config(total_frames: int) -> dict[str, Any]:
    """The run settings of a MyoHand task (its plugin's ``run_config``): the reference's PPO
    settings (the core's ``algo``/``collector`` defaults, Table 2's first column), two physics
    threads, an evaluation every 100k frames on 20 episodes (it feeds promotion) with the final
    task evaluated too, a checkpoint every 500k frames, ``total_frames`` in all."""
    return {
        "task": {
            "env": {"observation": "joints", "action_mapping": "sigmoid", "physics_threads": 2}
        },
        "eval": {"every_frames": 100_000, "episodes": 20, "num_envs": 10, "final_task": True},
        "checkpoint": {"every_frames": 500_000},
        "total_frames": total_frames,
    }


class HandTaskEnv:
    """``num_envs`` MyoHand simulators stepped together (see the module docstring).

    Subclasses set :attr:`reward_terms` (names, in the order of the weight vector),
    :attr:`metric_names`, :attr:`params_type`, :attr:`default_params`, :attr:`config_type` and
    :attr:`obs_layouts` (or :meth:`observation_layout`), and implement :meth:`_build_scene`,
    :meth:`_allocate` and the per-episode and per-step hooks.

    Args:
        num_envs: number of simulators.
        params: task parameters of the first episodes (see :meth:`set_params`; ``None``:
            :attr:`default_params`).
        config: run-wide options (observation variant, action map, threads, hand build;
            ``None``: ``config_type()``).
        seed: seed of the per-env random generators (see :meth:`seed`).
    """

    reward_terms: tuple[str, ...] = ()
    metric_names: tuple[str, ...] = ()
    params_type: type = object
    default_params: Any = None
    config_type: type[HandEnvConfig] = HandEnvConfig
    # Observation layouts by variant (see OBSERVATIONS): name -> slice.
    obs_layouts: dict[str, dict[str, slice]] = {}
    has_conditions = False
    # Step with MujocoBatch's split step (post-step kinematics computed; see MujocoBatch.step).
    split_step = False

    def __init__(
        self,
        num_envs: int,
        params: Any = None,
        config: HandEnvConfig | None = None,
        seed: int = 0,
    ) -> None:
        config = config or self.config_type()
        self.scene = self._build_scene(config)
        params = self.default_params if params is None else params
        layout = self.observation_layout(config.observation)
        self._setup(num_envs, params, config, seed, self.scene.model, layout)
        self._allocate()

    @classmethod
    def observation_layout(cls, observation: str) -> dict[str, slice]:
        """Observation layout (name -> slice) of variant ``observation``."""
        return cls.obs_layouts[observation]

    def _setup(
        self,
        num_envs: int,
        params: Any,
        config: HandEnvConfig,
        seed: int,
        model: mujoco.MjModel,
        layout: dict[str, slice],
    ) -> None:
        """Build the batch on ``model`` and allocate the per-env state (then seed)."""
        self.config = config
        self.sim = MujocoBatch(model, num_envs, config.physics_threads)
        self.num_envs = n = int(num_envs)
        self.action_size = NU
        self.layout = layout
        self.observation_size = max(s.stop for s in layout.values())
        self.max_episode_steps = config.episode_steps
        self.frame_skip = config.frame_skip
        self.dt = config.frame_skip * model.opt.timestep
        self._proprio = config.observation == "proprio"
        if self._proprio:  # _hand_blocks takes the muscle state as one block
            head = [layout[name] for name, _ in PROPRIO_HEAD]
            assert head == [slice(k * NU, (k + 1) * NU) for k in range(3)], head
        self._pending = self._check_params(params)
        self._constants_of: Any = None  # the params whose _build_constants _constants holds
        self._constants: Any = None
        self.params: list[Any] = [self._pending] * n
        nterms = len(self.reward_terms)
        self.weights = np.zeros((n, nterms))
        # Episode progress.
        self._every_env = np.arange(n)
        # How step addresses all envs: one env by its index, so that its per-env quantities are
        # scalars and its rows 1-D views (numpy does far less per operation on those); a batch
        # by a slice. The task code is written for either (``...``, last-axis reductions).
        self._all_rows: int | slice = 0 if n == 1 else slice(None)
        self.counter = np.zeros(n, dtype=np.int64)
        self.episode_return = np.zeros(n)
        self.solved_steps = np.zeros(n)
        self.effort_sum = np.zeros(n)
        self.ep_unstable = np.zeros(n)
        self.terms = np.zeros((n, nterms))  # the last step's reward terms
        # Envs start "not running": call reset() first (stepping them before is a no-op).
        self.done = np.ones(n, dtype=bool)
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        # The post-step state the physics workers copy out (views of the batch's state rows).
        self.qpos, self.qvel, self.act = self.sim.qpos, self.sim.qvel, self.sim.act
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
        if mask is None:
            idx = self._every_env
        else:  # ndarray.nonzero: np.flatnonzero's Python wrapper is slow cold (see rowops)
            idx = np.asarray(mask, dtype=bool).reshape(self.num_envs).nonzero()[0]
        for i in idx.tolist():
            self.params[i] = self._pending
            self._clear_episode(i)
            self._reset_one(i, self._pending)
        if idx.size:  # all envs: as step addresses them (one env by its index)
            self._reset_obs(self._all_rows if mask is None else idx)
        return self.obs.copy()

    def step(self, action: np.ndarray) -> StepResult:
        """Advance every running env by one control step (``frame_skip`` physics substeps)."""
        reward = self.step_in_place(action)
        return StepResult(
            self.obs.copy(),
            reward,
            self.terminated.copy(),
            self.truncated.copy(),
            self.episode_stats(),
        )

    def step_in_place(self, action: np.ndarray) -> np.ndarray:
        """:meth:`step` without its result: return the rewards and leave the observations and
        flags in :attr:`obs`, :attr:`terminated` and :attr:`truncated` (until the next step or
        reset); :meth:`episode_stats` gives the statistics."""
        n = self.num_envs
        muscle_ctrl(np.asarray(action).reshape(n, NU), self.config.action_mapping, out=self._ctrl)
        # count_nonzero rather than any(): no Python-level wrapper (see rowops)
        if not np.count_nonzero(self.done):  # the usual case: no index copies
            idx, sel = self._every_env, self._all_rows
        else:
            idx = sel = (~self.done).nonzero()[0]
        reward = np.zeros(n, dtype=np.float32)
        if idx.size:
            unstable = self._physics(idx, sel)
            self.counter[sel] += 1
            reward[sel] = self._advance(sel, unstable)
        return reward

    def episode_stats(self) -> dict[str, np.ndarray]:
        """The episode statistics :meth:`step` reports (``StepResult.episode``), as of now."""
        return {
            EPISODE_RETURN: self.episode_return.copy(),
            EPISODE_LENGTH: self.counter.astype(np.float64),
            UNSTABLE: self.ep_unstable.copy(),
            "solved_fraction": self.solved_steps / self.max_episode_steps,
            **self._episode_stats(),
        }

    def close(self) -> None:
        """Stop the physics threads."""
        self.sim.close()

    # --------------------------------------------------------------- RecordableEnv (optional)

    def step_record(self) -> dict[str, np.ndarray]:
        """The last step's hand state, muscle excitations/activations and reward terms."""
        return {**self._hand_record(), **self._terms_record()}

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' draws (task-specific)."""
        return {}

    # --------------------------------------------------------------------------- task hooks

    def _build_scene(self, config: Any) -> Any:
        """The compiled scene for the run-wide options ``config``: its ``model`` is what the
        batch steps, and the env keeps it as ``scene``."""
        raise NotImplementedError

    def _allocate(self) -> None:
        """Allocate the task's per-env state (``num_envs``, ``config`` and ``scene`` are set)."""

    def _reset_one(self, i: int, params: Any) -> None:
        """Start env ``i``'s episode with ``params``: draws, start state, gathered state (the
        bookkeeping is already cleared)."""
        raise NotImplementedError

    def _reset_obs(self, idx: Rows) -> None:
        """Write the observation rows of the envs ``idx`` just reset (as :attr:`Rows`)."""
        raise NotImplementedError

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Post-physics (worker thread): copy what the observation needs out of env ``i``
        beyond qpos, qvel and act (which :attr:`sim` captures); only called where
        :meth:`_gathers` is true."""

    def _gathers(self) -> bool:
        """Whether :meth:`_gather` has anything to do after each step (else it is skipped)."""
        return self._proprio

    def _capture(self, i: int) -> None:
        """After setting env ``i``'s start state: capture its state rows and gather."""
        m, d = self.sim.models[i], self.sim.datas[i]
        if self.split_step:
            mujoco.mj_step1(m, d)  # the post-reset state, as every split step leaves it
        self.sim.capture(i)
        self._gather(i, m, d)

    def _physics(self, idx: np.ndarray, sel: Rows) -> np.ndarray:
        """Step the envs ``idx`` (gathering their state); return their ``unstable`` flags.

        ``sel`` is the same envs as :meth:`_advance` gets them (a plain slice when every env
        runs)."""
        after = self._gather if self._gathers() else None
        unstable = self.sim.step(self._ctrl, self.frame_skip, idx, after, split=self.split_step)
        return unstable[sel]

    def _advance(self, sel: Rows, unstable: np.ndarray) -> np.ndarray:
        """Reward, termination, bookkeeping (:meth:`_finish_step`) and observations of the
        stepped envs ``sel`` (a plain slice when every env ran, else their indices); returns
        their rewards."""
        raise NotImplementedError

    def _episode_stats(self) -> dict[str, np.ndarray]:
        """The task's episode statistics after ``solved_fraction``, in report order."""
        raise NotImplementedError

    # ------------------------------------------------------------------------------ helpers

    def _params_constants(self, params: Any) -> Any:
        """What resets need of ``params`` (:meth:`_build_constants`), built once per params
        object: every reset until the next ``set_params`` uses the same one."""
        if self._constants_of is not params:
            self._constants_of, self._constants = params, self._build_constants(params)
        return self._constants

    def _build_constants(self, params: Any) -> Any:
        """The per-params constants a task's resets use (see :meth:`_params_constants`)."""
        return None

    def _check_params(self, params: Any) -> Any:
        if not isinstance(params, self.params_type):
            raise TypeError(
                f"{type(self).__name__} params must be {self.params_type.__name__}, "
                f"got {type(params).__name__}"
            )
        return params

    def _clear_episode(self, i: int) -> None:
        """Zero env ``i``'s episode statistics and flags (it is running again)."""
        self.counter[i] = 0
        self.episode_return[i] = 0.0
        self.solved_steps[i] = 0.0
        self.effort_sum[i] = 0.0
        self.ep_unstable[i] = 0.0
        self.terms[i] = 0.0
        self.done[i] = self.terminated[i] = self.truncated[i] = False

    def _act_norm(self, sel: Rows) -> np.ndarray:
        """``||act|| / 39`` of envs ``sel`` (the ``act_reg`` term and the effort)."""
        return row_norm(self.act[sel]) / NU

    def _finish_step(
        self,
        sel: Rows,
        terms: np.ndarray,
        solved: np.ndarray,
        act_norm: np.ndarray,
        failed: np.ndarray,
        unstable: np.ndarray,
    ) -> np.ndarray:
        """Reward and episode bookkeeping of the stepped envs ``sel``; returns their rewards.

        ``terms``, ``solved`` and ``act_norm`` must already be zeroed where ``unstable``.
        """
        reward = row_dot(self.weights[sel], terms)
        self.terms[sel] = terms
        self.episode_return[sel] += reward
        self.solved_steps[sel] += solved
        self.effort_sum[sel] += act_norm
        terminated = failed | unstable
        # ``a > b`` of booleans is ``a & ~b``, in one operation
        truncated = (self.counter[sel] >= self.max_episode_steps) > terminated
        self.terminated[sel] = terminated
        self.truncated[sel] = truncated
        self.done[sel] = terminated | truncated
        self.ep_unstable[sel] = unstable
        return reward

    def _finish_step_one(
        self,
        i: int,
        terms: list[float],
        solved: bool,
        act_norm: float,
        failed: bool,
        unstable: bool,
    ) -> float:
        """:meth:`_finish_step` of the one env ``i``, on Python scalars (the same numbers)."""
        row = self.terms[i]
        row[:] = terms
        # numpy's own sum: over longer rows it does not add left to right (the one-env test
        # caught a 9-term reward one ulp off)
        reward = float(row_dot(self.weights[i], row))
        self.episode_return[i] += reward
        self.solved_steps[i] += solved
        self.effort_sum[i] += act_norm
        terminated = failed or unstable
        truncated = not terminated and int(self.counter[i]) >= self.max_episode_steps
        self.terminated[i] = terminated
        self.truncated[i] = truncated
        self.done[i] = terminated or truncated
        self.ep_unstable[i] = unstable
        return reward

    def _stable_rows(self, sel: Rows, unstable: np.ndarray) -> tuple[Rows, Rows]:
        """``(good, rows)``: which of the stepped envs ``sel`` get a new observation (an unstable
        env keeps its previous, finite one) -- ``good`` indexes arrays over ``sel``, ``rows``
        the envs."""
        if any_true(unstable):
            good = ~unstable
            return good, np.arange(self.num_envs)[sel][good]
        return slice(None), sel

    def _effort(self) -> np.ndarray:
        """Mean ``||act|| / 39`` over each episode's steps so far."""
        return self.effort_sum / np.maximum(self.counter, 1)

    def _write_obs(self, rows: Rows, blocks: list[np.ndarray]) -> None:
        """Write the observation rows of envs ``rows`` as the concatenation of ``blocks``
        (``[..., k]`` each, in layout order): one numpy call for the whole row."""
        if isinstance(rows, np.ndarray):  # an index array: through a buffer
            self.obs[rows] = np.concatenate(blocks, axis=-1, dtype=np.float32)
        else:
            np.concatenate(blocks, axis=-1, out=self.obs[rows])

    def _write_obs_one(
        self, i: int, tail: list[float], joints: str, velocities: str | None
    ) -> None:
        """:meth:`_write_obs` of the one env ``i`` for layouts of the hand head
        (:meth:`_hand_blocks`), the task's values ``tail`` (Python floats) and the muscle
        activations last."""
        row = self.obs[i]
        start = 0
        for block in self._hand_blocks(i, joints, velocities):
            stop = start + block.shape[-1]
            row[start:stop] = block
            start = stop
        stop = start + len(tail)
        row[start:stop] = tail
        row[stop:] = self.act[i]

    def _hand_blocks(self, rows: Rows, joints: str, velocities: str | None) -> list[np.ndarray]:
        """The observation's hand head of envs ``rows``, as blocks for :meth:`_write_obs`:
        joint angles (and velocities x dt) or muscle state.

        ``joints``/``velocities`` name the layout entries of the ``joints`` variant; their
        sizes say how many of the first hand joints they hold.
        """
        lay = self.layout
        if self._proprio:  # lengths, velocities, forces: consecutive blocks, as in self.muscle
            muscle = self.muscle[rows]
            return [muscle.reshape(muscle.shape[:-2] + (3 * NU,))]
        s = lay[joints]
        blocks = [self.qpos[rows, : s.stop - s.start]]
        if velocities is not None:
            s = lay[velocities]
            blocks.append(self.qvel[rows, : s.stop - s.start] * self.dt)
        return blocks

    def _hand_record(self) -> dict[str, np.ndarray]:
        return {
            "qpos": self.qpos[:, :NJ].copy(),
            "qvel": self.qvel[:, :NJ].copy(),
            "ctrl": self._ctrl.copy(),
            "muscle_act": self.act.copy(),
        }

    def _terms_record(self) -> dict[str, np.ndarray]:
        terms = enumerate(self.reward_terms)
        return {f"reward/{name}": self.terms[:, k].copy() for k, name in terms}
