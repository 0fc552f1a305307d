"""Evaluate an sb3-contrib RecurrentPPO Baoding policy inside MyoSuite 3.0's ``BaodingEnv``.

This is the MyoSuite side of the Baoding parity benchmark: it runs the authors' own trained
policy (a ``policy.pth`` state dict of sb3-contrib's ``RecurrentActorCriticPolicy``, plus the
observation statistics of its ``VecNormalize`` as an ``.npz``) in MyoSuite's
``myoChallengeBaodingP1-v1`` and prints deterministic-rollout metrics as JSON.

What it emulates. The policy was trained in the reference's custom env (``CustomBaodingEnv`` of
amathislab/myochallenge, on MyoSuite 1.2), whose episodes start differently from stock MyoSuite.
The physics, observation (86 values), action map and ``solved`` test are MyoSuite's own; this
script replaces only the episode start and the task parameters, from ``--params``:

* per episode: ellipse radii, period (static targets when the period is infinite), direction
  (ccw / cw / hold / random), and the start angle ``theta_1 = 3 pi / 4 + phase``
  (``theta_2 = theta_1 - pi``); the target angle at control counter ``c`` is
  ``s 2 pi c dt / T + theta_i``;
* RSI (``rsi_probability > 0``): the phase is U(-pi, pi) in every episode; with probability
  ``rsi_probability`` the env takes ONE ``step(zeros(39))`` from the initial pose, the balls'
  free-joint x, y are set to the targets' x, y read from that step's observation (initial z and
  orientation kept), the hand goes back to its initial pose at rest, the muscle activation of
  that step is kept, and the episode continues from counter 1 (that step is no agent step);
* without RSI: phase 0 with probability ``overlap_probability``, else U(-L, L)
  (``init_angle_limit`` L) or U(0, 2 pi) (L null); the balls start at the model default;
* ball mass, radius and friction drawn per ball and written into ``body_mass``, ``geom_size`` and
  ``geom_friction`` only, with no recompile (as the 2022 code did; MyoSuite 3.0's P2 env would
  recompute the derived constants, so the P1 id is used and the draws are made here);
* finger noise: one scalar for the thumb joints, one for the finger flexions;
* drop threshold and success radius set on the env; 200 agent steps unless a ball drops.

Why standalone. MyoSuite 3.0 pins ``gymnasium<1.3`` and ``myo-sim==0.2.3``, which this
project's environment does not have, so this file runs only under a separate MyoSuite venv's
python and imports nothing from ``curriculum_rl``; the main bench calls it in a subprocess.

Usage::

    /path/to/msenv/bin/python bench/myosuite_baoding_eval.py --policy policy.pth \\
        --normalizer obs_norm.npz --params '{"period": "inf", "task": "ccw", ...}' \\
        --episodes 50 --seed 0 [--out result.json]

``--params`` takes the JSON text or ``@path`` of a JSON file. Reproducible: episode ``i`` draws
from ``numpy.random.default_rng([seed, i])`` in a fixed order whatever the parameters.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import myosuite  # noqa: F401  (registers the MyoSuite env ids with gymnasium)
import numpy as np
import torch
from myosuite.envs.myo.tasks.challenge.baoding import BaodingEnv, Task
from torch import nn

ENV_ID = "myoChallengeBaodingP1-v1"
EPISODE_STEPS = 200
GOAL_LENGTH = 1000  # entries of the goal-angle table; the counter reaches at most 201
STATIC_PERIOD = 1e30  # a period at or above this (or "inf") means static targets
NOMINAL_START_ANGLE = 3.0 * math.pi / 4.0
THUMB_JOINTS = [4, 5, 6]
FINGER_FLEXION_JOINTS = [7, 9, 10, 11, 13, 14, 15, 17, 18, 19, 21, 22]
TASK_SIGNS = {"ccw": 1.0, "cw": -1.0, "hold": 0.0}
RANDOM_TASK_ORDER = ("hold", "cw", "ccw")
SIGN_TO_TASK = {1.0: Task.BAODING_CCW, -1.0: Task.BAODING_CW, 0.0: Task.HOLD}
WEIGHT_KEYS = ("pos_dist_1", "pos_dist_2", "alive", "solved", "act_reg")
OPTIONAL_WEIGHT_KEYS = ("sparse", "done")  # the reference's other reward terms


# ── Task parameters ─────────────────────────────────────────────────────────


@dataclass(frozen=True)
class TaskParams:
    """The reference task semantics of one evaluation (all fields required in ``--params``)."""

    period: tuple[float, float]
    """Target period range in seconds; both ends >= ``STATIC_PERIOD`` means static targets."""
    task: str
    """``ccw``, ``cw``, ``hold`` or ``random`` (uniform over the three, per episode)."""
    rsi_probability: float
    """> 0 enables RSI (random phase every episode, ball relocation with this probability)."""
    init_angle_limit: float | None
    """Without RSI: phase U(-L, L); ``None``: U(0, 2 pi)."""
    overlap_probability: float
    """Without RSI: probability of phase 0 (targets on the default balls)."""
    x_radius: tuple[float, float]
    y_radius: tuple[float, float]
    ball_mass: tuple[float, float]
    ball_radius: tuple[float, float]
    ball_friction_delta: tuple[float, float, float]
    """Friction per ball ~ U(nominal - delta, nominal + delta), per component."""
    finger_noise: float
    drop_threshold: float
    success_radius: float
    weights: dict[str, float]
    """Reward weights of the reference (only for the reported return, not the metrics)."""

    @property
    def static(self) -> bool:
        """Whether the targets never move."""
        return self.period[0] >= STATIC_PERIOD


def _number(value: Any, name: str) -> float:
    """A JSON number, with ``"inf"`` allowed, as a float."""
    if isinstance(value, str) and value.strip().lower() in ("inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"--params: {name} must be a number, got {value!r}")
    return float(value)


def _range(value: Any, name: str, size: int = 2) -> tuple[float, ...]:
    """A list of ``size`` numbers as a float tuple."""
    if not isinstance(value, list | tuple) or len(value) != size:
        raise ValueError(f"--params: {name} must be a list of {size} numbers, got {value!r}")
    return tuple(_number(v, name) for v in value)


def parse_params(raw: dict[str, Any]) -> TaskParams:
    """Validate the ``--params`` object and convert it to :class:`TaskParams`.

    Args:
        raw: The decoded JSON object.

    Returns:
        The task parameters.

    Raises:
        ValueError: On a missing, unknown or malformed key.
    """
    required = set(TaskParams.__dataclass_fields__)
    missing, unknown = required - raw.keys(), raw.keys() - required
    if missing or unknown:
        raise ValueError(f"--params: missing keys {sorted(missing)}, unknown {sorted(unknown)}")

    period_raw = raw["period"]
    if isinstance(period_raw, list | tuple):
        lo, hi = _range(period_raw, "period")
    else:
        lo = hi = _number(period_raw, "period")
    if (lo >= STATIC_PERIOD) != (hi >= STATIC_PERIOD) or not 0 < lo <= hi:
        raise ValueError(
            f"--params: period must be 0 < lo <= hi, both finite or both static: {lo}, {hi}"
        )

    task = raw["task"]
    if task not in (*TASK_SIGNS, "random"):
        raise ValueError(f"--params: task must be ccw, cw, hold or random, got {task!r}")
    limit = raw["init_angle_limit"]
    weights = raw["weights"]
    if (
        not isinstance(weights, dict)
        or not set(WEIGHT_KEYS) <= set(weights)
        or not set(weights) <= {*WEIGHT_KEYS, *OPTIONAL_WEIGHT_KEYS}
    ):
        raise ValueError(
            f"--params: weights must have the keys {list(WEIGHT_KEYS)}"
            f" (optionally {list(OPTIONAL_WEIGHT_KEYS)}), got {weights!r}"
        )
    params = TaskParams(
        period=(lo, hi),
        task=task,
        rsi_probability=_number(raw["rsi_probability"], "rsi_probability"),
        init_angle_limit=None if limit is None else _number(limit, "init_angle_limit"),
        overlap_probability=_number(raw["overlap_probability"], "overlap_probability"),
        x_radius=_range(raw["x_radius"], "x_radius"),
        y_radius=_range(raw["y_radius"], "y_radius"),
        ball_mass=_range(raw["ball_mass"], "ball_mass"),
        ball_radius=_range(raw["ball_radius"], "ball_radius"),
        ball_friction_delta=_range(raw["ball_friction_delta"], "ball_friction_delta", 3),
        finger_noise=_number(raw["finger_noise"], "finger_noise"),
        drop_threshold=_number(raw["drop_threshold"], "drop_threshold"),
        success_radius=_number(raw["success_radius"], "success_radius"),
        weights={k: _number(v, f"weights.{k}") for k, v in weights.items()},
    )
    for name in ("rsi_probability", "overlap_probability"):
        if not 0.0 <= getattr(params, name) <= 1.0:
            raise ValueError(f"--params: {name} must lie in [0, 1]")
    return params


# ── Policy ──────────────────────────────────────────────────────────────────


@dataclass(frozen=True)
class ObsNormalizer:
    """SB3 ``VecNormalize`` observation transform: ``clip((x - mean) / sqrt(var + eps))``."""

    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float

    @classmethod
    def load(cls, path: Path) -> ObsNormalizer:
        """Read ``obs_mean``, ``obs_var``, ``clip_obs`` and ``epsilon`` from an ``.npz``."""
        with np.load(path, allow_pickle=False) as npz:
            return cls(
                mean=np.asarray(npz["obs_mean"], dtype=np.float64),
                var=np.asarray(npz["obs_var"], dtype=np.float64),
                clip=float(npz["clip_obs"]),
                epsilon=float(npz["epsilon"]),
            )

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalise one observation; float32 for the network."""
        z = (np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)


class RecurrentActor(nn.Module):
    """The actor half of sb3-contrib's ``RecurrentActorCriticPolicy``, deterministic.

    ``lstm_actor`` (one layer) -> ``mlp_extractor.policy_net`` (Linear + activation per layer,
    possibly none) -> ``action_net``; the action is the Gaussian mean clipped to [-1, 1]. Sizes
    come from the weight shapes, so LSTM 128 / 256 and any actor MLP load alike.
    """

    def __init__(self, state_dict: dict[str, torch.Tensor], activation: type[nn.Module]) -> None:
        super().__init__()
        w_ih, w_hh = state_dict["lstm_actor.weight_ih_l0"], state_dict["lstm_actor.weight_hh_l0"]
        if "lstm_actor.weight_ih_l1" in state_dict:
            raise ValueError("only one-layer actor LSTMs are supported")
        self.lstm = nn.LSTM(input_size=w_ih.shape[1], hidden_size=w_hh.shape[1])
        self.lstm.load_state_dict(
            {
                k.removeprefix("lstm_actor."): v
                for k, v in state_dict.items()
                if k.startswith("lstm_actor.")
            }
        )
        prefix = "mlp_extractor.policy_net."
        indices = sorted(
            {int(k[len(prefix) :].split(".")[0]) for k in state_dict if k.startswith(prefix)}
        )
        if indices != list(range(0, 2 * len(indices), 2)):
            raise ValueError(f"unexpected policy_net layout: Linear layers at {indices}")
        layers: list[nn.Module] = []
        for i in indices:
            weight, bias = state_dict[f"{prefix}{i}.weight"], state_dict[f"{prefix}{i}.bias"]
            linear = nn.Linear(weight.shape[1], weight.shape[0])
            linear.load_state_dict({"weight": weight, "bias": bias})
            layers += [linear, activation()]
        self.policy_net = nn.Sequential(*layers)
        weight = state_dict["action_net.weight"]
        self.action_net = nn.Linear(weight.shape[1], weight.shape[0])
        self.action_net.load_state_dict({"weight": weight, "bias": state_dict["action_net.bias"]})
        self.obs_dim = int(w_ih.shape[1])
        self.act_dim = int(weight.shape[0])
        self._state: tuple[torch.Tensor, torch.Tensor] | None = None

    def reset(self) -> None:
        """Zero the LSTM state (episode start)."""
        self._state = None

    @torch.inference_mode()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """One deterministic step from a normalised observation."""
        x = torch.from_numpy(obs).view(1, 1, -1)
        out, self._state = self.lstm(x, self._state)
        mean = self.action_net(self.policy_net(out[0, 0]))
        return np.clip(mean.numpy().astype(np.float32), -1.0, 1.0)


def load_actor(path: Path, activation: str) -> RecurrentActor:
    """Load the actor from an sb3 ``policy.pth`` state dict."""
    state_dict = torch.load(path, weights_only=True, map_location="cpu")
    act_cls = {"relu": nn.ReLU, "tanh": nn.Tanh}[activation]
    return RecurrentActor(state_dict, act_cls).eval()


# ── Env with the reference's episode start ──────────────────────────────────


@dataclass(frozen=True)
class EpisodeDraws:
    """Every random number of one episode start, drawn in a fixed order."""

    task: str
    x_radius: float
    y_radius: float
    period: float
    rsi_phase: float
    rsi_coin: float
    overlap_coin: float
    limit_phase: float
    masses: tuple[float, float]
    frictions: tuple[np.ndarray, np.ndarray]
    radii: tuple[float, float]
    thumb_noise: float
    finger_noise: float


def draw_episode(
    rng: np.random.Generator, p: TaskParams, nominal_friction: np.ndarray
) -> EpisodeDraws:
    """Draw one episode's random numbers; the same count whatever the parameters."""
    random_task = RANDOM_TASK_ORDER[int(rng.integers(len(RANDOM_TASK_ORDER)))]
    x_r = rng.uniform(*p.x_radius)
    y_r = rng.uniform(*p.y_radius)
    period = math.inf if p.static else rng.uniform(*p.period)
    if p.static:
        rng.uniform()  # keep the stream aligned with the dynamic case
    rsi_phase = rng.uniform(-math.pi, math.pi)
    rsi_coin, overlap_coin = rng.uniform(), rng.uniform()
    unit = rng.uniform(-1.0, 1.0)
    limit = p.init_angle_limit
    limit_phase = (unit + 1.0) * math.pi if limit is None else unit * limit
    masses = (rng.uniform(*p.ball_mass), rng.uniform(*p.ball_mass))
    delta = np.asarray(p.ball_friction_delta)
    frictions = tuple(
        rng.uniform(nominal_friction - delta, nominal_friction + delta) for _ in range(2)
    )
    radii = (rng.uniform(*p.ball_radius), rng.uniform(*p.ball_radius))
    thumb = rng.uniform(-math.pi / 18.0, math.pi / 18.0) * p.finger_noise
    finger = rng.uniform(0.0, math.pi / 6.0) * p.finger_noise
    return EpisodeDraws(
        task=random_task if p.task == "random" else p.task,
        x_radius=float(x_r),
        y_radius=float(y_r),
        period=float(period),
        rsi_phase=float(rsi_phase),
        rsi_coin=float(rsi_coin),
        overlap_coin=float(overlap_coin),
        limit_phase=float(limit_phase),
        masses=(float(masses[0]), float(masses[1])),
        frictions=(frictions[0], frictions[1]),
        radii=(float(radii[0]), float(radii[1])),
        thumb_noise=float(thumb),
        finger_noise=float(finger),
    )


class ReferenceBaoding:
    """MyoSuite 3.0's ``BaodingEnv`` (P1 id) with the reference's episode start.

    Args:
        params: Task semantics.
        seed: Seed of ``env.reset`` (MyoSuite's own draws are all overwritten here).
    """

    def __init__(self, params: TaskParams, seed: int) -> None:
        self.params = params
        self.wrapped = gym.make(ENV_ID)
        env = self.wrapped.unwrapped
        if not isinstance(env, BaodingEnv):
            raise TypeError(f"{ENV_ID} is {type(env).__name__}, expected BaodingEnv")
        self.env = env
        self.wrapped.reset(seed=seed)
        model = env.model
        self.ball_bodies = (env.object1_bid, env.object2_bid)
        self.ball_geoms = (env.object1_gid, env.object2_gid)
        self.ball_qpos = tuple(self._free_joint_qposadr(model, b) for b in self.ball_bodies)
        self.nominal_friction = model.geom_friction[env.object1_gid].copy()
        self.init_qpos = np.asarray(env._init_qpos, dtype=np.float64).copy()
        self.init_qvel = np.asarray(env._init_qvel, dtype=np.float64).copy()
        env.drop_th = params.drop_threshold
        env.proximity_th = params.success_radius
        self.rsi_used = False

    @staticmethod
    def _free_joint_qposadr(model: mujoco.MjModel, body: int) -> int:
        """qpos address of the free joint of a ball body."""
        for j in range(model.njnt):
            if model.jnt_bodyid[j] == body and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                return int(model.jnt_qposadr[j])
        raise ValueError(f"body {model.body(body).name} has no free joint")

    def _goal_table(self, sign: float, period: float) -> np.ndarray:
        """Angle offsets (both balls) for counters 0 .. GOAL_LENGTH - 1."""
        if math.isinf(period):
            sign = 0.0
        rate = 0.0 if sign == 0.0 else sign * 2.0 * math.pi * self.env.dt / period
        angles = rate * np.arange(GOAL_LENGTH, dtype=np.float64)
        return np.stack([angles, angles], axis=1)

    def _place_targets(self) -> None:
        """Target sites at the goal of the current counter (palm frame, z unchanged)."""
        env, model = self.env, self.env.model
        offset = env.goal[env.counter]
        for sid, angle, radius_x, radius_y in (
            (env.target1_sid, offset[0] + env.ball_1_starting_angle, env.x_radius, env.y_radius),
            (env.target2_sid, offset[1] + env.ball_2_starting_angle, env.x_radius, env.y_radius),
        ):
            model.site_pos[sid, 0] = radius_x * math.cos(angle) + env.center_pos[0]
            model.site_pos[sid, 1] = radius_y * math.sin(angle) + env.center_pos[1]

    def reset(self, draws: EpisodeDraws) -> np.ndarray:
        """Start an episode as the reference's custom env does; returns the first observation."""
        p, env, model, data = self.params, self.env, self.env.model, self.env.data
        self.wrapped.reset()  # MyoSuite's own reset; everything it drew is overwritten below

        for body, geom, mass, friction, radius in zip(
            self.ball_bodies,
            self.ball_geoms,
            draws.masses,
            draws.frictions,
            draws.radii,
            strict=True,
        ):
            model.body_mass[body] = mass  # no mj_setConst / recompile, as in the 2022 code
            model.geom_friction[geom] = friction
            model.geom_size[geom, 0] = radius

        rsi_enabled = p.rsi_probability > 0.0
        if rsi_enabled:
            phase = draws.rsi_phase
        elif draws.overlap_coin < p.overlap_probability:
            phase = 0.0
        else:
            phase = draws.limit_phase
        sign = TASK_SIGNS[draws.task]
        env.which_task = SIGN_TO_TASK[sign]
        env.ball_1_starting_angle = NOMINAL_START_ANGLE + phase
        env.ball_2_starting_angle = env.ball_1_starting_angle - math.pi
        env.x_radius, env.y_radius = draws.x_radius, draws.y_radius
        env.goal = self._goal_table(sign, draws.period)
        env.counter = 0

        mujoco.mj_resetData(model, data)
        data.qpos[:] = self.init_qpos
        data.qvel[:] = self.init_qvel
        self._place_targets()
        mujoco.mj_forward(model, data)

        qpos = self.init_qpos.copy()
        self.rsi_used = rsi_enabled and draws.rsi_coin < p.rsi_probability
        if self.rsi_used:
            env.step(np.zeros(model.nu, dtype=np.float32))  # targets at counter 0; then 1
            # The targets' world x, y of that step's observation (obs[35:37], obs[38:40]),
            # read in float64 from where the observation takes them.
            b1, b2 = self.ball_qpos
            qpos[b1 : b1 + 2] = data.site_xpos[env.target1_sid, :2]
            qpos[b2 : b2 + 2] = data.site_xpos[env.target2_sid, :2]
        if p.finger_noise:
            qpos[THUMB_JOINTS] += draws.thumb_noise
            qpos[FINGER_FLEXION_JOINTS] += draws.finger_noise
        if self.rsi_used or p.finger_noise:
            env.set_state(qpos, self.init_qvel)  # keeps data.act (and time) as they are
        return np.asarray(env.get_obs(), dtype=np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, bool, bool, float]:
        """One agent step: ``(obs, solved, dropped, reference dense reward)``."""
        obs, _, terminated, _, info = self.env.step(action)
        rwd = info["rwd_dict"]
        terms = {
            "pos_dist_1": rwd["pos_dist_1"],
            "pos_dist_2": rwd["pos_dist_2"],
            "alive": float(not rwd["done"]),
            "solved": float(rwd["solved"]),
            "act_reg": rwd["act_reg"],
            "sparse": rwd["sparse"],
            "done": float(rwd["done"]),
        }
        reward = float(sum(w * terms[k] for k, w in self.params.weights.items()))
        return obs, bool(rwd["solved"]), bool(terminated), reward

    def close(self) -> None:
        """Close the gymnasium env."""
        self.wrapped.close()


# ── Evaluation ──────────────────────────────────────────────────────────────


def evaluate(
    actor: RecurrentActor,
    normalizer: ObsNormalizer,
    params: TaskParams,
    episodes: int,
    seed: int,
) -> dict[str, Any]:
    """Run ``episodes`` deterministic episodes and collect the metrics."""
    start = time.perf_counter()
    sim = ReferenceBaoding(params, seed)
    lengths: list[int] = []
    fractions: list[float] = []
    returns: list[float] = []
    rsi_episodes = 0
    try:
        for episode in range(episodes):
            draws = draw_episode(
                np.random.default_rng([seed, episode]), params, sim.nominal_friction
            )
            obs = sim.reset(draws)
            rsi_episodes += sim.rsi_used
            actor.reset()
            solved_steps, ret, length, dropped = 0, 0.0, 0, False
            while length < EPISODE_STEPS and not dropped:
                obs, solved, dropped, reward = sim.step(actor.act(normalizer(obs)))
                length += 1
                solved_steps += solved
                ret += reward
            lengths.append(length)
            fractions.append(solved_steps / EPISODE_STEPS)
            returns.append(ret)
    finally:
        sim.close()
    frac = np.asarray(fractions)
    sem = float(frac.std(ddof=1) / math.sqrt(len(frac))) if len(frac) > 1 else 0.0
    return {
        "env": f"myosuite {importlib.metadata.version('myosuite')} BaodingEnv",
        "env_id": ENV_ID,
        "episodes": episodes,
        "seed": seed,
        "mean_episode_length": float(np.mean(lengths)),
        "solved_fraction": float(frac.mean()),
        "solved_fraction_sem": sem,
        "mean_episode_return": float(np.mean(returns)),
        "rsi_episodes": rsi_episodes,
        "episode_lengths": lengths,
        "solved_fractions": fractions,
        "seconds": time.perf_counter() - start,
    }


def _read_params(text: str) -> dict[str, Any]:
    """``--params`` as JSON text or ``@file``."""
    if text.startswith("@"):
        text = Path(text[1:]).read_text()
    raw = json.loads(text)
    if not isinstance(raw, dict):
        raise ValueError("--params must be a JSON object")
    return raw


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", type=Path, required=True, help="sb3 policy.pth state dict")
    parser.add_argument("--normalizer", type=Path, required=True, help="obs statistics .npz")
    parser.add_argument("--params", required=True, help="task semantics: JSON text or @file")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="JSON file (default: stdout)")
    parser.add_argument(
        "--activation",
        choices=("relu", "tanh"),
        default="relu",
        help="actor MLP activation (the reference lineage: relu; sb3's default: tanh)",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0:
        parser.error("--episodes must be >= 1 and --seed >= 0")
    try:
        params = parse_params(_read_params(args.params))
    except (ValueError, json.JSONDecodeError) as err:
        parser.error(str(err))

    torch.set_num_threads(1)
    actor = load_actor(args.policy, args.activation)
    normalizer = ObsNormalizer.load(args.normalizer)
    if normalizer.mean.shape != (actor.obs_dim,):
        parser.error(
            f"normalizer has {normalizer.mean.shape} values, policy expects {actor.obs_dim}"
        )
    result = evaluate(actor, normalizer, params, args.episodes, args.seed)
    text = json.dumps(result, indent=2)
    if args.out is None:
        print(text)
    else:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
