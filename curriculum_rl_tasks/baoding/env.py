"""``BaodingEnv``: MyoChallenge-2022 Baoding balls as a batched env (``BatchedEnv`` protocol).

``N`` MyoHand simulators are stepped together (frame skip 10 at 0.0025 s: 40 Hz control, 200-step
episodes), and observation, reward and episode statistics are computed for all of them with
array operations. Semantics (MyoSuite's ``baoding.py`` unless stated):

* Targets. Per episode a task (HOLD 0 / CW 1 / CCW 2), start angle ``t1_0`` (``t2_0 = t1_0 - pi``),
  ellipse radii and period ``T`` are drawn; at control step ``c`` the target angles are
  ``t_i = s 2 pi c dt / T + t_i0`` with ``s = 0, -1, +1``. Step ``k`` (1-based) uses ``c = k - 1``
  (set before its physics), so its observation and reward use that target; the reset
  observation shows ``c = 0`` too (MyoSuite's counter-before-increment order). After the
  reference RSI's zero-action step the trajectory runs one step ahead (``c = k``). The targets live
  in the ``trapezium_r`` frame and move with the hand: their world positions are computed from
  that body's post-step pose rather than written into shared site positions (see
  :meth:`BaodingEnv.sync_target_sites` for rendering).
* Observation (``joints``, 86) of step ``k``: the post-physics state -- hand qpos, ball centres,
  ball linear velocities times dt, target positions (the step's targets on the moved hand), the
  target-ball errors and the muscle activations, all in world frame. MyoSuite gets the same
  numbers from an extra ``mj_forward`` after ``mj_step``; here everything but the target
  positions is read from the state itself, and the targets' frame comes from ``MujocoBatch``'s
  split step (post-step kinematics at no extra cost). See :data:`OBS_LAYOUT`.
* Reward ``sum_k w_k r_k`` with ``pos_dist_i = -d_i``, ``alive = not fallen``,
  ``solved = (d1 < eps)(d2 < eps)(not fallen)``, ``act_reg = -||act|| / 39``.
* Termination when a ball's centre is below the drop threshold (or the physics is unstable);
  truncation at ``episode_steps``.
* Episode statistics: ``solved_fraction`` = solved steps / ``episode_steps`` (the paper's
  Equation 1 with T = 200: steps after an early drop count as unsolved), ``effort`` = mean over
  the episode's steps of ``||act|| / 39`` (MyoSuite's ``effort``, i.e. ``-act_reg``),
  ``episode_return``, ``episode_length``, ``unstable`` and ``condition`` (0 hold, 1 cw, 2 ccw).

Call :meth:`BaodingEnv.reset` before the first step. Stepping an env whose episode has ended
(without ``reset``) leaves it untouched: same observation, zero reward, the same done flags and
episode statistics again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from curriculum_rl.envs.batched import CONDITION
from curriculum_rl.envs.mujoco_batch import muscle_ctrl
from curriculum_rl.envs.rowops import any_true, column_stack, rotate_rows_each, row_norm
from curriculum_rl_tasks.baoding import scene as scene_lib
from curriculum_rl_tasks.baoding.params import (
    CCW,
    CONDITION_NAMES,
    CW,
    HOLD,
    NOMINAL_BALL_FRICTION,
    PHASE_1,
    START_ANGLE,
    TASK_SIGN,
    BaodingEnvConfig,
    BaodingParams,
    period_range,
)
from curriculum_rl_tasks.myohand import hand_spec, muscles
from curriculum_rl_tasks.myohand.hand_env import NJ, NU, PROPRIO_HEAD, HandTaskEnv, Rows, obs_layout

# Observation layouts: name -> slice. "joints" is MyoSuite's 86-dim layout; "proprio" replaces
# the 23 joint angles by the 39 muscle lengths (m), velocities (m/s) and forces (N, negative =
# pulling), computed at the post-step state, and keeps the rest.
_TAIL = (
    ("ball1_pos", 3), ("ball1_vel_dt", 3), ("ball2_pos", 3), ("ball2_vel_dt", 3),
    ("target1_pos", 3), ("target2_pos", 3), ("target1_err", 3), ("target2_err", 3),
    ("act", NU),
)  # fmt: skip
OBS_LAYOUT: dict[str, dict[str, slice]] = {
    "joints": obs_layout((("hand_qpos", NJ),), _TAIL),
    "proprio": obs_layout(PROPRIO_HEAD, _TAIL),
}
OBS_SIZE = {name: layout["act"].stop for name, layout in OBS_LAYOUT.items()}

# noise_fingers: thumb joints (qpos 4-6) get one U(+-10 deg n), finger flexions one U(0, 30 deg n).
_THUMB_NOISE_JOINTS = np.array([4, 5, 6])
_FINGER_FLEXION_JOINTS = np.array([7, 9, 10, 11, 13, 14, 15, 17, 18, 19, 21, 22])
_TASK_CODE = {"hold": HOLD, "cw": CW, "ccw": CCW}
# Reward terms, in the order of BaodingEnv.terms and of the params' weight_* fields.
REWARD_TERMS = ("pos_dist_1", "pos_dist_2", "alive", "solved", "act_reg")
# Layout of the per-reset vector of uniforms.
_U_TASK, _U_RSI, _U_PHASE, _U_OVERLAP, _U_ANGLE, _U_XR, _U_YR, _U_PERIOD = range(8)
_U_MASS, _U_RADIUS, _U_FRICTION = 8, 10, 12
_U_THUMB = _U_FRICTION + 6
_U_FINGERS = _U_THUMB + 1
_U_SIZE = _U_FINGERS + 1


@dataclass(frozen=True)
class _DrawPlan:
    """What each reset needs of one params object, as arrays: ``U(low, low + span)`` of
    (x radius, y radius, period, mass 1, mass 2, radius 1, radius 2), the friction deltas and
    the reward weights."""

    low: np.ndarray
    span: np.ndarray
    friction_delta: np.ndarray
    weights: np.ndarray


class BaodingEnv(HandTaskEnv):
    """``num_envs`` Baoding-balls simulators stepped together (a ``BatchedEnv``; the arguments
    are :class:`~curriculum_rl_tasks.myohand.hand_env.HandTaskEnv`'s)."""

    reward_terms = REWARD_TERMS
    metric_names = ("solved_fraction", "effort")
    params_type = BaodingParams
    default_params = PHASE_1
    config_type = BaodingEnvConfig
    obs_layouts = OBS_LAYOUT
    has_conditions = True
    condition_names = CONDITION_NAMES
    split_step = True  # the post-step kinematics (the targets' frame) for free

    def _build_scene(self, config: BaodingEnvConfig) -> scene_lib.BaodingScene:
        return scene_lib.compile_baoding(config.hand)

    def _allocate(self) -> None:
        n = self.num_envs
        # Per-episode draws.
        self.condition = np.zeros(n, dtype=np.int64)
        self.theta0 = np.zeros(n)
        self.omega = np.zeros(n)
        self.x_radius = np.zeros(n)
        self.y_radius = np.zeros(n)
        self.drop_threshold = np.zeros(n)
        self.success_radius = np.zeros(n)
        self.period = np.zeros(n)
        # Control steps the target trajectory runs ahead of the episode's step counter (1 after
        # the reference RSI's zero-action step, else 0).
        self.target_lead = np.zeros(n, dtype=np.int64)
        self._rsi_ctrl = muscle_ctrl(np.zeros(NU), self.config.action_mapping)
        # Ball physics currently in each model: radius, mass, friction (3), per ball.
        self.ball_physics = np.tile(self._nominal_ball(), (n, 2, 1))
        # This step's targets in the trapezium frame, and each episode's whole target path
        # (control steps 0 .. episode_steps, drawn at reset): a step only picks its row.
        self.target_local = np.zeros((n, 2, 3))
        self._target_rows = self.target_local.reshape(n, 6)  # a view
        steps = self.max_episode_steps + 1
        self._target_path = np.zeros((n * steps, 6))  # env i's step c: row i * steps + c
        self._path_start = np.arange(n, dtype=np.int64) * steps
        self._path_steps = np.arange(steps, dtype=np.int64)
        # Post-step buffers filled by the physics workers (besides qpos, qvel, act, muscle).
        self.trap_pos = np.zeros((n, 3))  # post-step pose of the targets' frame
        self.trap_mat = np.zeros((n, 9))
        trap = self.scene.trapezium
        self._trap_views = [(d.xpos[trap], d.xmat[trap]) for d in self.sim.datas]
        # [n, 2, 3] views of both balls' positions and velocities in the gathered state.
        self._balls = _two_rows(self.qpos, self.scene.ball_qpos)
        self._ball_vel = _two_rows(self.qvel, self.scene.ball_qvel)
        self._ball_adr = tuple(int(a) for a in self.scene.ball_qpos)  # for _advance_one
        self._ball_vel_adr = tuple(int(a) for a in self.scene.ball_qvel)

    # --------------------------------------------------------------- RecordableEnv (optional)

    def episode_record(self) -> dict[str, np.ndarray]:
        """The running episodes' draws: task, ellipse, period, start angle, ball physics."""
        out = {
            CONDITION: self.condition.astype(np.float64),
            "x_radius": self.x_radius.copy(),
            "y_radius": self.y_radius.copy(),
            "period": self.period.copy(),
            "start_angle": self.theta0.copy(),
        }
        for b in range(2):
            out[f"size_{b + 1}"] = self.ball_physics[:, b, 0].copy()
            out[f"mass_{b + 1}"] = self.ball_physics[:, b, 1].copy()
            for k in range(3):
                out[f"friction_{b + 1}_{k}"] = self.ball_physics[:, b, 2 + k].copy()
        return out

    # ---------------------------------------------------------------------------- internals

    def _physics(self, idx: np.ndarray, sel: Rows) -> np.ndarray:
        # This step's targets: counter before the increment (plus the RSI step's lead).
        steps = self.counter[sel] + self.target_lead[sel]
        self._target_rows[sel] = self._target_path[self._path_start[sel] + steps]
        return super()._physics(idx, sel)

    def _episode_stats(self) -> dict[str, np.ndarray]:
        return {"effort": self._effort(), CONDITION: self.condition.astype(np.float64)}

    @staticmethod
    def _nominal_ball() -> np.ndarray:
        return np.array(
            [scene_lib.NOMINAL_BALL_RADIUS, scene_lib.NOMINAL_BALL_MASS, *NOMINAL_BALL_FRICTION]
        )

    def _reset_one(self, i: int, p: BaodingParams) -> None:
        # One draw of all uniforms in a fixed layout (see _U_*), whatever the params: the stream
        # never depends on branches, and one generator call is far cheaper than thirty.
        u = self.rngs[i].random(_U_SIZE)
        code = min(int(3.0 * u[_U_TASK]), 2) if p.task == "random" else _TASK_CODE[p.task]
        relocate = u[_U_RSI] < p.rsi_probability  # RSI: balls onto the targets
        overlap = u[_U_OVERLAP] < p.overlap_probability
        plan: _DrawPlan = self._params_constants(p)
        # U(lo, hi) of ellipse radii, period, masses and radii (exactly lo where lo == hi).
        values = plan.low + plan.span * u[_U_XR : _U_RADIUS + 2]
        x_r, y_r, period = values[0], values[1], values[2]
        phys = np.empty((2, 5))
        phys[:, 0] = values[5:7]
        phys[:, 1] = values[3:5]
        phys[:, 2:] = NOMINAL_BALL_FRICTION + plan.friction_delta * (
            2.0 * u[_U_FRICTION : _U_FRICTION + 6].reshape(2, 3) - 1.0
        )
        thumb_noise = 2.0 * u[_U_THUMB] - 1.0  # one draw for the thumb, one for the fingers (F4)
        finger_noise = u[_U_FINGERS]
        reference_rsi = self.config.rsi == "reference"
        # Reference RSI: every episode of an RSI stage gets the random phase; only the ball
        # relocation is drawn with rsi_probability. "above_hand": both only when drawn.
        phased = p.rsi_probability > 0.0 and (reference_rsi or relocate)

        if phased:
            theta0 = START_ANGLE + math.pi * (2.0 * u[_U_PHASE] - 1.0)
        elif overlap:
            theta0 = START_ANGLE
        elif p.init_angle_limit is None:
            theta0 = 2.0 * math.pi * u[_U_ANGLE]
        else:
            theta0 = START_ANGLE + p.init_angle_limit * (2.0 * u[_U_ANGLE] - 1.0)
        self.condition[i] = code
        self.theta0[i] = theta0
        self.omega[i] = TASK_SIGN[code] * 2.0 * math.pi / period
        self.x_radius[i], self.y_radius[i] = x_r, y_r
        self.period[i] = period
        self.drop_threshold[i] = p.drop_threshold
        self.success_radius[i] = p.success_radius
        self.weights[i] = plan.weights

        if (phys != self.ball_physics[i]).any():
            own = self.sim.writable_model(i)
            derived = self.config.ball_physics == "myosuite_3"
            for b in range(2):
                if (phys[b] != self.ball_physics[i, b]).any():
                    scene_lib.set_ball_physics(
                        own, self.scene, b, *phys[b, :2], phys[b, 2:], derived=derived
                    )
            self.ball_physics[i] = phys
        m, d = self.sim.models[i], self.sim.datas[i]
        self.sim.reset_data(i)
        q = hand_spec.palm_up_qpos()
        n = p.finger_noise
        q[_THUMB_NOISE_JOINTS] += math.radians(10.0) * n * thumb_noise
        q[_FINGER_FLEXION_JOINTS] += math.radians(30.0) * n * finger_noise
        d.qpos[:NJ] = q
        self._place_target_path(i)
        self.target_lead[i] = 0
        if relocate and reference_rsi:
            self._rsi_zero_step(i, m, d)
        elif relocate:
            mujoco.mj_kinematics(m, d)
            self._balls_on_targets(i, m, d)
        self._capture(i)

    def _build_constants(self, p: BaodingParams) -> _DrawPlan:
        ranges = (p.x_radius, p.y_radius, period_range(p.period), p.ball_mass, p.ball_mass)
        ranges += (p.ball_radius, p.ball_radius)
        low = np.array([r[0] for r in ranges], dtype=np.float64)
        high = np.array([r[1] for r in ranges], dtype=np.float64)
        span = np.zeros_like(low)  # 0 where low == high (a static period: inf, inf)
        np.subtract(high, low, out=span, where=high != low)
        weights = (p.weight_pos_dist_1, p.weight_pos_dist_2, p.weight_alive)
        weights += (p.weight_solved, p.weight_act_reg)
        return _DrawPlan(
            low=low,
            span=span,
            friction_delta=np.asarray(p.ball_friction_delta, dtype=np.float64),
            weights=np.array(weights, dtype=np.float64),
        )

    def _rsi_zero_step(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """The reference's RSI: one zero-action control step from the start state, then the
        balls' (x, y) onto the targets' (x, y) as that step's observation shows them, with the
        balls' start height and the hand's start pose and velocities restored; the muscle
        activation of the step is kept and the target trajectory stays one step ahead."""
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        d.ctrl[:] = self._rsi_ctrl
        mujoco.mj_step(m, d, self.frame_skip)
        mujoco.mj_kinematics(m, d)  # the observation's post-step kinematics
        targets = self._targets_of(i, d)
        for b, adr in enumerate(self.scene.ball_qpos):
            qpos[adr : adr + 2] = targets[b, :2]
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        self.target_lead[i] = 1

    def _balls_on_targets(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """RSI ``above_hand``: put each ball at its target's (x, y), resting ``RSI_CLEARANCE``
        above the hand."""
        targets = self._targets_of(i, d)
        for b in range(2):
            scene_lib.place_above_hand(m, d, self.scene, b, targets[b, :2], targets[b, 2] + 0.1)

    def _targets_of(self, i: int, d: mujoco.MjData) -> np.ndarray:
        """``[2, 3]`` world positions of env ``i``'s targets on the kinematics in ``d``."""
        trap = self.scene.trapezium
        return d.xpos[trap] + self.target_local[i] @ d.xmat[trap].reshape(3, 3).T

    def _place_target_path(self, i: int) -> None:
        """Draw env ``i``'s target path for its episode (the trapezium frame, control steps 0 ..
        ``episode_steps``: ``scene_lib.target_local`` of the angles) and set step 0's targets."""
        steps = self._path_steps
        theta = np.empty((steps.size, 2))
        theta1 = theta[:, 0]
        np.multiply(self.omega[i : i + 1], steps, out=theta1)
        theta1 *= self.dt
        theta1 += self.theta0[i]
        np.subtract(theta1, math.pi, out=theta[:, 1])
        start = self._path_start[i]
        path = self._target_path[start : start + steps.size].reshape(-1, 2, 3)
        path[:, :, 0] = self.x_radius[i] * np.cos(theta) + scene_lib.TARGET_CENTER[0]
        path[:, :, 1] = self.y_radius[i] * np.sin(theta) + scene_lib.TARGET_CENTER[1]
        path[:, :, 2] = scene_lib.TARGET_Z
        self.target_local[i] = path[0]

    def sync_target_sites(self, i: int) -> mujoco.MjModel:
        """Write env ``i``'s current targets into its model's target sites (e.g. to render it).

        Stepping never reads the sites (target positions come from the trapezium frame), and
        the model may be shared with other envs, so call this right before rendering env ``i``.
        """
        model = self.sim.models[i]
        model.site_pos[self.scene.target_site] = self.target_local[i]
        return model

    def _gathers(self) -> bool:
        return True

    def _gather(self, i: int, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Post-physics (worker thread): the targets' frame (and muscle state) of the post-step
        state, which the split step leaves computed."""
        if self._proprio:
            muscles.read_muscles(m, d, self.muscle[i], after_step1=True)
        xpos, xmat = self._trap_views[i]
        self.trap_pos[i] = xpos
        self.trap_mat[i] = xmat

    def _advance(self, sel: Rows, unstable: np.ndarray) -> np.ndarray:
        """Reward, termination, episode bookkeeping and observations of the stepped envs ``sel``."""
        if type(sel) is int:  # one env: Python floats (see _advance_one)
            return self._advance_one(sel, bool(unstable))
        balls = self._balls[sel]
        targets = self._targets_world(sel)
        err = targets - balls  # [..., 2, 3]
        dist = row_norm(err)  # [..., 2]
        low = balls[..., 2] < self.drop_threshold[sel, None]
        fallen = low[..., 0] | low[..., 1]
        close = dist < self.success_radius[sel, None]
        solved = close[..., 0] & close[..., 1] & ~fallen
        act_norm = self._act_norm(sel)
        if any_true(unstable):  # an unstable step earns nothing (all terms 0)
            dist[unstable] = 0.0
            act_norm = np.where(unstable, 0.0, act_norm)
            fallen = fallen | unstable
            solved = solved & ~unstable
        terms = column_stack(-dist[..., 0], -dist[..., 1], ~fallen, solved, -act_norm)
        reward = self._finish_step(sel, terms, solved, act_norm, fallen, unstable)
        # Observations; an unstable env keeps its previous (finite) one.
        good, rows = self._stable_rows(sel, unstable)
        self._write_ball_obs(rows, balls[good], targets[good], err[good])
        return reward

    def _advance_one(self, i: int, unstable: bool) -> float:
        """:meth:`_advance` of the one env ``i``, on Python floats: at one env the ~30 numpy
        calls of the array path, each on a handful of values, cost more than the arithmetic.

        Bit for bit the array path's numbers (tested): the same operations in the same order,
        three-value sums left to right as numpy reduces them (longer sums stay numpy calls).
        """
        balls, targets, err = self._ball_targets_one(i)
        d1 = math.sqrt(err[0] * err[0] + err[1] * err[1] + err[2] * err[2])
        d2 = math.sqrt(err[3] * err[3] + err[4] * err[4] + err[5] * err[5])
        drop = float(self.drop_threshold[i])
        fallen = balls[2] < drop or balls[5] < drop
        radius = float(self.success_radius[i])
        solved = d1 < radius and d2 < radius and not fallen
        act_norm = float(row_norm(self.act[i])) / NU
        if unstable:  # an unstable step earns nothing (all terms 0)
            d1 = d2 = act_norm = 0.0
            fallen, solved = True, False
        terms = [-d1, -d2, float(not fallen), float(solved), -act_norm]
        reward = self._finish_step_one(i, terms, solved, act_norm, fallen, unstable)
        if not unstable:  # an unstable env keeps its previous (finite) observation
            self._write_ball_obs_one(i, balls, targets, err)
        return reward

    def _ball_targets_one(self, i: int) -> tuple[list[float], list[float], list[float]]:
        """Env ``i``'s ball centres, world targets (:meth:`_targets_one`) and target - ball
        errors, ``[x1, y1, z1, x2, y2, z2]`` each, from the gathered state."""
        q = self.qpos[i].tolist()
        a1, a2 = self._ball_adr
        balls = q[a1 : a1 + 3] + q[a2 : a2 + 3]
        targets = self._targets_one(i)
        return balls, targets, [t - b for t, b in zip(targets, balls, strict=True)]

    def _targets_one(self, i: int) -> list[float]:
        """Env ``i``'s world target positions ``[x1, y1, z1, x2, y2, z2]`` as
        :meth:`_targets_world` computes them, on Python floats."""
        p = self.trap_pos[i].tolist()
        r = self.trap_mat[i].tolist()
        local = self._target_rows[i].tolist()
        out = []
        for k in (0, 3):
            x, y, z = local[k : k + 3]
            out += [
                p[0] + (x * r[0] + y * r[1] + z * r[2]),
                p[1] + (x * r[3] + y * r[4] + z * r[5]),
                p[2] + (x * r[6] + y * r[7] + z * r[8]),
            ]
        return out

    def _write_ball_obs_one(
        self, i: int, balls: list[float], targets: list[float], err: list[float]
    ) -> None:
        """:meth:`_write_ball_obs` of the one env ``i``, from Python floats (``[x1, y1, z1,
        x2, y2, z2]`` each)."""
        v = self.qvel[i].tolist()
        dt = self.dt
        b1, b2 = self._ball_vel_adr
        tail = balls[0:3] + [x * dt for x in v[b1 : b1 + 3]]
        tail += balls[3:6] + [x * dt for x in v[b2 : b2 + 3]]
        self._write_obs_one(i, tail + targets + err, "hand_qpos", None)

    def _targets_world(self, sel: Rows) -> np.ndarray:
        """``[..., 2, 3]`` world target positions from the gathered trapezium poses."""
        mat = self.trap_mat[sel]
        rot = mat.reshape(mat.shape[:-1] + (3, 3))
        return self.trap_pos[sel, None, :] + rotate_rows_each(self.target_local[sel], rot)

    def _reset_obs(self, idx: Rows) -> None:
        """Observation rows of envs ``idx`` from the gathered state (used at reset)."""
        if type(idx) is int:  # one env: as _advance_one
            self._write_ball_obs_one(idx, *self._ball_targets_one(idx))
            return
        balls = self._balls[idx]
        targets = self._targets_world(idx)
        self._write_ball_obs(idx, balls, targets, targets - balls)

    def _write_ball_obs(
        self, rows: Rows, balls: np.ndarray, targets: np.ndarray, err: np.ndarray
    ) -> None:
        """Observation rows of envs ``rows`` from their balls, targets and errors (``[..., 2,
        3]`` each) and the gathered state."""
        vel_dt = self._ball_vel[rows] * self.dt
        blocks = self._hand_blocks(rows, "hand_qpos", None)
        blocks += (balls[..., 0, :], vel_dt[..., 0, :], balls[..., 1, :], vel_dt[..., 1, :])
        blocks += (targets[..., 0, :], targets[..., 1, :], err[..., 0, :], err[..., 1, :])
        blocks.append(self.act[rows])
        self._write_obs(rows, blocks)


def _two_rows(state: np.ndarray, starts: tuple[int, int] | list[int]) -> np.ndarray:
    """A read-only ``[n, 2, 3]`` view of ``state[:, s : s + 3]`` for both ``starts``."""
    first, second = (int(a) for a in starts)
    assert second > first
    strides = (state.strides[0], (second - first) * state.itemsize, state.itemsize)
    view = state[:, first:]
    return np.lib.stride_tricks.as_strided(view, (len(state), 2, 3), strides, writeable=False)
