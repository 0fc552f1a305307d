"""Task-agnostic helpers for batched MuJoCo environments (one ``MjModel``/``MjData`` per env).

A :class:`BatchedEnv` built on MuJoCo keeps ``N`` independent simulators. This module holds the
pieces every such task needs, so task modules only describe their scene, observation and reward:

* :class:`MujocoBatch` -- per-env data and per-env models (copied on first write, since a
  MyoHand model holds ~50 MB of meshes and only geometry randomisation needs a private copy),
  stepped ``N x nstep`` substeps on a persistent thread pool. ``mujoco.mj_step`` releases the
  GIL, so threads scale on the physics. Each worker copies its env's post-step time, qpos,
  qvel and act into one row of :attr:`MujocoBatch.state` with a single ``mj_getState`` call
  and judges instability with two scalar tests, so the per-env Python between two ``mj_step``
  calls is a handful of attribute reads (the rows' finiteness is one array sum afterwards); an
  optional per-env callback gathers whatever else the observation needs while the data is hot
  in cache.
* :func:`muscle_ctrl` -- the action -> muscle-excitation maps (MyoSuite's sigmoid, or linear).
* :func:`is_unstable` -- MuJoCo's instability verdict for one env (warning counters, non-finite
  state), which a batched env turns into ``terminated=True`` and ``episode["unstable"]=1``.
* :func:`spawn_generators` -- per-env ``np.random.Generator`` s from one seed, so draws never
  depend on thread scheduling or on which envs reset together.

Why threads rather than ``mujoco.rollout``: rollout steps from a flat state vector through
per-thread scratch data, so each control step would pay a state copy in and out and lose the
solver warm start between control steps; persistent per-env ``MjData`` keep both for free and
let the observation code read the post-step data directly.
"""

from __future__ import annotations

import copy
import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

MUSCLE_ACTION_MAPPINGS = ("sigmoid", "linear")
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
# What every worker copies out of its env after stepping, in this order: time, qpos, qvel, act.
GATHERED_STATE = int(
    mujoco.mjtState.mjSTATE_TIME
    | mujoco.mjtState.mjSTATE_QPOS
    | mujoco.mjtState.mjSTATE_QVEL
    | mujoco.mjtState.mjSTATE_ACT
)

# Warnings after which MuJoCo's state is not trustworthy (it resets the data on them itself).
UNSTABLE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)


def muscle_ctrl(
    action: np.ndarray, mapping: str = "sigmoid", out: np.ndarray | None = None
) -> np.ndarray:
    """Map policy actions to muscle excitations in ``[0, 1]``.

    Args:
        action: ``[..., nu]`` actions; clipped to ``[-1, 1]`` first.
        mapping: ``"sigmoid"``: ``1 / (1 + exp(-5 (a - 0.5)))`` as MyoSuite's ``normalize_act``
            (so ``a=-1 -> 0.00055``, ``a=0 -> 0.076``, ``a=1 -> 0.924``); ``"linear"``:
            ``(a + 1) / 2`` (the full excitation range).
        out: optional float64 output array of the same shape.

    Returns:
        The excitations (``out`` if given).
    """
    # A float64 copy first, minimum/maximum rather than np.clip, and 0-d array constants rather
    # than Python floats: the same values, with less of numpy's casting, Python-level wrapping
    # and scalar conversion, which is most of the cost on one env's 39 values (see rowops).
    a = np.empty(np.shape(action)) if out is None else out
    a[...] = action
    np.minimum(a, _ONE, out=a)
    np.maximum(a, _MINUS_ONE, out=a)
    if mapping == "sigmoid":
        np.subtract(a, _HALF, out=a)
        np.multiply(a, _MINUS_FIVE, out=a)
        np.exp(a, out=a)
        np.add(a, _ONE, out=a)
        np.divide(_ONE, a, out=a)  # np.reciprocal's value, through a faster loop
    elif mapping == "linear":
        np.add(a, _ONE, out=a)
        np.multiply(a, _HALF, out=a)
    else:
        raise ValueError(f"unknown muscle action mapping {mapping!r}; use {MUSCLE_ACTION_MAPPINGS}")
    return a


_ONE, _MINUS_ONE, _HALF, _MINUS_FIVE = (np.array(v) for v in (1.0, -1.0, 0.5, -5.0))
_SUM = np.add.reduce  # ndarray.sum without its Python-level wrapper


def spawn_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators derived from ``seed`` (``SeedSequence(seed).spawn(n)``)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(n)]


_UNSTABLE_SLICE = slice(min(UNSTABLE_WARNINGS), max(UNSTABLE_WARNINGS) + 1)
assert len(UNSTABLE_WARNINGS) == _UNSTABLE_SLICE.stop - _UNSTABLE_SLICE.start


def is_unstable(data: mujoco.MjData, check_finite: bool = True) -> bool:
    """Whether MuJoCo flagged an instability or the state holds non-finite values.

    MuJoCo itself checks qpos/qvel/qacc every step, counts a BADQPOS/BADQVEL/BADQACC warning
    and resets the data. The finiteness test (a NaN or inf anywhere makes a sum non-finite) also
    catches values written from outside the step; a batched env that copies qpos/qvel anyway
    can skip it here and test its copies vectorised (``check_finite=False``).
    """
    if data.warning.number[_UNSTABLE_SLICE].any():
        return True
    return check_finite and not math.isfinite(data.qpos.sum() + data.qvel.sum() + data.qacc.sum())


def default_num_threads() -> int:
    """Physics threads to use when none are given: the CPUs this process may run on, at most 8."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(8, cpus))


class ThreadPool:
    """A persistent pool running a per-index function on ``num_threads`` threads.

    The calling thread works too, so ``num_threads=1`` runs everything inline with no thread
    machinery. Indices are handed out dynamically (a shared iterator), which balances envs whose
    steps take unequal time (contacts, resets). The function must release the GIL for most of
    its run (e.g. ``mj_step``) for the threads to help.
    """

    def __init__(self, num_threads: int = 1) -> None:
        if num_threads < 1:
            raise ValueError(f"num_threads must be >= 1, got {num_threads}")
        self.num_threads = int(num_threads)
        self._executor = (
            ThreadPoolExecutor(max_workers=self.num_threads - 1, thread_name_prefix="mj-physics")
            if self.num_threads > 1
            else None
        )
        self._lock = threading.Lock()

    def map(self, fn: Callable[[int], None], indices: Sequence[int]) -> None:
        """Call ``fn(i)`` for every ``i`` in ``indices`` (any order); re-raise the first error."""
        if self._executor is None or len(indices) < 2:
            for i in indices:
                fn(i)
            return
        it = iter(indices)

        def worker() -> None:
            while True:
                with self._lock:
                    i = next(it, None)
                if i is None:
                    return
                fn(i)

        helpers = min(self.num_threads - 1, len(indices) - 1)
        futures = [self._executor.submit(worker) for _ in range(helpers)]
        try:
            worker()
        finally:  # never return (or raise) while helpers still run
            errors = [f.exception() for f in futures]
        for error in errors:
            if error is not None:
                raise error

    def close(self) -> None:
        """Stop the worker threads."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None


class MujocoBatch:
    """``N`` MuJoCo simulators: per-env data and copy-on-write models, stepped on a thread pool.

    All envs start on one shared copy of ``model`` (read-only while stepping, so threads may share
    it). :meth:`writable_model` gives env ``i`` its own deep copy the first time it needs to
    change the model (geometry/mass randomisation); after that ``models[i]`` is private.

    :attr:`state` (``[N, 1 + nq + nv + na]``) holds every env's time, qpos, qvel and act as of
    its last :meth:`step` or :meth:`capture`; :attr:`time`, :attr:`qpos`, :attr:`qvel` and
    :attr:`act` are views of its columns, so task code reads the whole batch without copies.

    Args:
        model: the compiled model (copied once; the caller's object is never written).
        num_envs: number of simulators.
        num_threads: physics threads (see :class:`ThreadPool`); ``None``: the default count.
    """

    def __init__(
        self, model: mujoco.MjModel, num_envs: int, num_threads: int | None = None
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.base_model = copy.deepcopy(model)
        self.models: list[mujoco.MjModel] = [self.base_model] * self.num_envs
        self.datas: list[mujoco.MjData] = [mujoco.MjData(self.base_model) for _ in self.models]
        threads = default_num_threads() if num_threads is None else int(num_threads)
        self.pool = ThreadPool(max(1, min(threads, num_envs)))
        # The integration state of a fresh MjData (qpos0, zero velocity, activation, warm start,
        # controls and applied forces): what reset_data restores.
        self._reset_state = np.zeros(mujoco.mj_stateSize(self.base_model, _INTEGRATION))
        mujoco.mj_getState(self.base_model, self.datas[0], self._reset_state, _INTEGRATION)
        m = self.base_model
        self.state = np.zeros((num_envs, mujoco.mj_stateSize(m, GATHERED_STATE)))
        self.time = self.state[:, 0]
        self.qpos = self.state[:, 1 : 1 + m.nq]
        self.qvel = self.state[:, 1 + m.nq : 1 + m.nq + m.nv]
        self.act = self.state[:, 1 + m.nq + m.nv :]
        for i in range(num_envs):
            self.capture(i)
        self._all = list(range(num_envs))
        self._rows = list(self.state)  # row views, made once
        self._timestep = float(m.opt.timestep)
        self._ctrl: np.ndarray | None = None
        self._nstep = 1
        self._split = False
        self._min_advance = 0.0  # below this advance of its time in a step, an env went unstable
        self._bad = np.zeros(num_envs, dtype=bool)  # the workers' instability verdicts
        self._after: Callable[[int, mujoco.MjModel, mujoco.MjData], None] | None = None

    def reset_data(self, i: int) -> None:
        """Reset env ``i``'s data for stepping: like ``mj_resetData``, but ~20x cheaper.

        ``mj_resetData`` clears the whole ~0.5 MB data buffer (~0.1 ms when it is not in cache,
        as after stepping other envs); everything ``mj_step`` reads besides the integration
        state is recomputed from it at the start of the step, so restoring that state (and the
        warning counters) gives bit-identical trajectories (tested). Call :meth:`capture` once
        the start state is set.
        """
        d = self.datas[i]
        mujoco.mj_setState(self.models[i], d, self._reset_state, _INTEGRATION)
        d.warning.number[:] = 0

    def capture(self, i: int) -> None:
        """Copy env ``i``'s time, qpos, qvel and act into its row of :attr:`state`."""
        mujoco.mj_getState(self.models[i], self.datas[i], self.state[i], GATHERED_STATE)

    def writable_model(self, i: int) -> mujoco.MjModel:
        """Env ``i``'s own model, deep-copied from the shared one on first use."""
        if self.models[i] is self.base_model:
            self.models[i] = copy.deepcopy(self.base_model)
        return self.models[i]

    def step(
        self,
        ctrl: np.ndarray,
        nstep: int,
        indices: Sequence[int] | np.ndarray | None = None,
        after_step: Callable[[int, mujoco.MjModel, mujoco.MjData], None] | None = None,
        check_finite: bool = True,
        split: bool = False,
    ) -> np.ndarray:
        """Set ``ctrl[i]`` and advance env ``i`` by ``nstep`` substeps, for each index.

        Args:
            ctrl: ``[N, nu]`` float64 C-contiguous controls (rows of envs not in ``indices``
                are ignored).
            nstep: substeps per env.
            indices: envs to step (default all).
            after_step: optional ``after_step(i, model, data)`` run in the worker thread right
                after env ``i``'s physics and :meth:`capture` (e.g. copying site positions into
                batch arrays); it runs with the GIL, so keep it short.
            check_finite: also count a NaN or inf in a stepped env's :attr:`state` row as
                unstable (MuJoCo only checks qpos, qvel and qacc, and resets the data).
            split: step as ``mj_step2 · mj_step x (nstep - 1) · mj_step1``: the same substeps as
                ``mj_step(m, d, nstep)`` (bit-identical for the Euler integrator), but each
                substep's position/velocity stage runs at the end of the previous one, so the
                data's kinematics (``xpos``, ``site_xpos``, tendon and actuator lengths) are
                those of the post-step state at no extra cost. The data must have had
                ``mj_step1`` run on its current state (after a reset, say) before the first such
                step.

        Returns:
            ``unstable``: ``[N]`` bool, true for stepped envs whose physics went unstable in this
            call; false elsewhere. ``after_step`` still runs for them.

        Instability is what MuJoCo itself flags (BADQPOS, BADQVEL or BADQACC): on those it
        resets the data, which sets its time back to 0, so a stepped env whose time did not
        advance by ``nstep`` timesteps went unstable. An env that started the step at time 0
        (its episode's first step) cannot be judged that way; its warning counters are read.
        """
        n = self.num_envs
        if indices is None or len(indices) == n:
            rows: slice | np.ndarray = slice(None)  # every env: plain views, no index copies
            order = self._all
        else:
            rows = np.asarray(indices, dtype=np.intp)
            order = rows.tolist()
        self._ctrl, self._nstep, self._after, self._split = ctrl, int(nstep), after_step, split
        self._min_advance = (nstep - 0.5) * self._timestep
        bad = self._bad
        bad.fill(False)
        self.pool.map(self._step_one, order)
        self._ctrl = self._after = None
        # A NaN or inf anywhere makes the sum non-finite; only then are rows told apart.
        if check_finite:
            stepped = self.state if order is self._all else self.state[rows]
            if not math.isfinite(_SUM(stepped, None)):
                bad[rows] |= ~np.isfinite(stepped.sum(1))
        return bad.copy()

    def _step_one(self, i: int) -> None:
        # The verdict is judged here with scalars: after the physics the caches are cold, and
        # the array operations that judged the batch afterwards cost ~0.1 ms a step.
        m, d = self.models[i], self.datas[i]
        t0 = d.time
        mujoco.mj_setState(m, d, self._ctrl[i], _CTRL)
        if self._split:
            mujoco.mj_step2(m, d)
            if self._nstep > 1:
                mujoco.mj_step(m, d, self._nstep - 1)
            mujoco.mj_step1(m, d)
        else:
            mujoco.mj_step(m, d, self._nstep)
        mujoco.mj_getState(m, d, self._rows[i], GATHERED_STATE)
        # MuJoCo resets the data (time 0) on an instability; an env that started at time 0
        # (its episode's first step) is judged by its warning counters instead.
        if d.time < t0 + self._min_advance or (t0 == 0.0 and is_unstable(d, check_finite=False)):
            self._bad[i] = True
        if self._after is not None:
            self._after(i, m, d)

    def map(self, fn: Callable[[int], None], indices: Sequence[int] | None = None) -> None:
        """Run ``fn(i)`` on the pool for the given envs (e.g. a batch of resets)."""
        self.pool.map(fn, range(self.num_envs) if indices is None else indices)

    def close(self) -> None:
        """Stop the thread pool; the models and data stay readable."""
        self.pool.close()
