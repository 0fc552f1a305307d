"""A point mass that must reach and hold a target: the framework's fast test-bed task.

A 2-D point with force control and viscous damping starts at the origin; a target appears at
``target_distance`` in a random direction. The observation is the point's position and velocity
and the target's offset; the reward is the negative distance (weighted by ``distance_weight``;
0 makes the task sparse) plus a bonus inside the success radius. ``solved_fraction`` is the
fraction of the episode's steps spent inside that radius (counting all ``episode_steps``, as
Baoding's Equation 1 does), so far targets are harder: the point must cross more distance
first, and overshoot is easier.

For rollout datasets (``curriculum_rl.analysis``) the env is a ``RecordableEnv``:
:meth:`PointMassEnv.step_record` gives ``qpos`` (position), ``qvel`` (velocity), ``ctrl`` (the
clipped action, the force command), and the reward terms ``reward/distance`` and
``reward/solved``; :meth:`PointMassEnv.episode_record` gives the episode's target
(``target_distance``, ``target_angle``, ``target_x``, ``target_y``) and ``success_radius``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curriculum_rl.envs.batched import EPISODE_LENGTH, EPISODE_RETURN, UNSTABLE, StepResult


@dataclass(frozen=True)
class PointMassParams:
    """The knobs the curriculum turns."""

    # Distance of the target from the start (m).
    target_distance: float = 1.0
    # Radius inside which a step counts as solved (m).
    success_radius: float = 0.1
    # Reward bonus per solved step.
    solved_bonus: float = 1.0
    # Weight of the dense ``-distance`` reward term; 0 leaves only the bonus (a sparse task,
    # where a far target is found by chance only rarely: what curricula are for).
    distance_weight: float = 1.0


@dataclass(frozen=True)
class PointMassEnvConfig:
    """Run-wide options of the point-mass env."""

    # Control steps per episode.
    episode_steps: int = 40
    # Control period (s).
    dt: float = 0.05
    # Largest acceleration (m/s^2) at |action| = 1.
    max_accel: float = 8.0
    # Viscous damping (1/s).
    damping: float = 2.0


class PointMassEnv:
    """``num_envs`` point masses stepped together with array operations (a ``BatchedEnv``)."""

    metric_names = ("solved_fraction", "final_distance")
    observation_size = 6
    action_size = 2

    def __init__(
        self,
        num_envs: int,
        params: PointMassParams | None = None,
        config: PointMassEnvConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.num_envs = num_envs
        self.config = config or PointMassEnvConfig()
        self.max_episode_steps = self.config.episode_steps
        self._pending = params or PointMassParams()
        n = num_envs
        self.pos = np.zeros((n, 2))
        self.vel = np.zeros((n, 2))
        self.target = np.zeros((n, 2))
        self.angle = np.zeros(n)
        self.last_ctrl = np.zeros((n, 2))
        self.last_distance = np.zeros(n)
        self.last_solved = np.zeros(n)
        self.radius = np.full(n, self._pending.success_radius)
        self.bonus = np.full(n, self._pending.solved_bonus)
        self.distance_weight = np.full(n, self._pending.distance_weight)
        self.steps = np.zeros(n, dtype=np.int64)
        self.ret = np.zeros(n)
        self.solved_steps = np.zeros(n)
        self.seed(seed)

    def seed(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def set_params(self, params: PointMassParams) -> None:
        self._pending = params

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        idx = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        p = self._pending
        angle = self._rng.uniform(-np.pi, np.pi, size=idx.size)
        self.target[idx] = p.target_distance * np.stack([np.cos(angle), np.sin(angle)], -1)
        self.angle[idx] = angle
        self.pos[idx] = 0.0
        self.vel[idx] = 0.0
        self.radius[idx] = p.success_radius
        self.bonus[idx] = p.solved_bonus
        self.distance_weight[idx] = p.distance_weight
        self.steps[idx] = 0
        self.ret[idx] = 0.0
        self.solved_steps[idx] = 0.0
        return self._obs()

    def step(self, action: np.ndarray) -> StepResult:
        c = self.config
        a = np.clip(action, -1.0, 1.0)
        self.vel += (c.max_accel * a - c.damping * self.vel) * c.dt
        self.pos += self.vel * c.dt
        dist = np.linalg.norm(self.target - self.pos, axis=-1)
        solved = dist < self.radius
        reward = -self.distance_weight * dist + self.bonus * solved
        self.last_ctrl, self.last_distance, self.last_solved = a, dist, self.bonus * solved
        self.steps += 1
        self.ret += reward
        self.solved_steps += solved
        truncated = self.steps >= self.max_episode_steps
        terminated = np.zeros(self.num_envs, dtype=bool)
        episode = {
            EPISODE_RETURN: self.ret.copy(),
            EPISODE_LENGTH: self.steps.astype(np.float64),
            UNSTABLE: np.zeros(self.num_envs),
            "solved_fraction": self.solved_steps / self.max_episode_steps,
            "final_distance": dist,
        }
        return StepResult(self._obs(), reward.astype(np.float32), terminated, truncated, episode)

    def step_record(self) -> dict[str, np.ndarray]:
        """Per-step quantities of the last step (``RecordableEnv``)."""
        return {
            "qpos": self.pos.copy(),
            "qvel": self.vel.copy(),
            "ctrl": self.last_ctrl.copy(),
            "reward/distance": -self.distance_weight * self.last_distance,
            "reward/solved": self.last_solved.copy(),
        }

    def episode_record(self) -> dict[str, np.ndarray]:
        """Task parameters of the running episodes (``RecordableEnv``)."""
        return {
            "target_distance": np.linalg.norm(self.target, axis=-1),
            "target_angle": self.angle.copy(),
            "target_x": self.target[:, 0].copy(),
            "target_y": self.target[:, 1].copy(),
            "success_radius": self.radius.copy(),
        }

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.pos, self.vel, self.target - self.pos], -1).astype(np.float32)

    def close(self) -> None:
        pass
