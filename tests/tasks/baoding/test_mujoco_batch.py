"""The generic MuJoCo batching helpers (curriculum_rl.envs.mujoco_batch)."""

from __future__ import annotations

import threading

import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.mujoco_batch import (
    MujocoBatch,
    ThreadPool,
    is_unstable,
    muscle_ctrl,
    spawn_generators,
)

XML = """
<mujoco><worldbody>
  <body><freejoint/><geom size="0.1" mass="1"/></body>
  <body pos="1 0 0"><joint name="a" type="hinge"/><geom size="0.1" mass="1"/></body>
  <body pos="2 0 0"><joint name="b" type="hinge"/><geom size="0.1" mass="1"/></body>
</worldbody>
<actuator><motor joint="a"/><motor joint="b"/></actuator></mujoco>
"""


def test_muscle_ctrl_maps() -> None:
    a = np.array([-2.0, -1.0, 0.0, 0.5, 1.0])
    assert muscle_ctrl(a, "sigmoid") == pytest.approx(
        [0.000553, 0.000553, 0.075858, 0.5, 0.924142], abs=1e-6
    )
    assert muscle_ctrl(a, "linear") == pytest.approx([0.0, 0.0, 0.5, 0.75, 1.0])
    out = np.empty(5)
    assert muscle_ctrl(a, "linear", out=out) is out
    with pytest.raises(ValueError):
        muscle_ctrl(a, "tanh")


def test_spawned_generators_are_reproducible_and_distinct() -> None:
    a = [g.random() for g in spawn_generators(5, 3)]
    assert a == [g.random() for g in spawn_generators(5, 3)]
    assert len(set(a)) == 3
    assert a != [g.random() for g in spawn_generators(6, 3)]


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_thread_pool_visits_each_index_once(threads: int) -> None:
    pool = ThreadPool(threads)
    seen, lock = [], threading.Lock()

    def fn(i: int) -> None:
        with lock:
            seen.append(i)

    pool.map(fn, list(range(17)))
    assert sorted(seen) == list(range(17))

    def bad(i: int) -> None:
        if i == 5:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        pool.map(bad, list(range(9)))
    pool.close()


def test_batch_copy_on_write_and_instability() -> None:
    model = mujoco.MjModel.from_xml_string(XML)
    batch = MujocoBatch(model, 3, num_threads=2)
    assert all(m is batch.base_model for m in batch.models) and batch.base_model is not model
    own = batch.writable_model(1)
    own.body_mass[1] = 5.0
    assert batch.models[1] is own and batch.models[0] is batch.base_model
    assert batch.base_model.body_mass[1] == 1.0 and batch.writable_model(1) is own

    seen = []
    batch.datas[2].qvel[0] = np.nan
    ctrl = np.ones((3, 2))
    unstable = batch.step(ctrl, 5, [0, 2], after_step=lambda i, m, d: seen.append(i))
    assert unstable.tolist() == [False, False, True] and sorted(seen) == [0, 2]
    assert batch.datas[0].time == pytest.approx(5 * model.opt.timestep)
    assert batch.datas[1].time == 0.0  # not stepped
    assert batch.datas[0].ctrl == pytest.approx([1.0, 1.0])
    d = mujoco.MjData(model)
    assert not is_unstable(d)
    d.qpos[0] = np.inf
    assert is_unstable(d) and not is_unstable(d, check_finite=False)
    batch.close()


def test_reset_data_matches_mj_reset_data() -> None:
    model = mujoco.MjModel.from_xml_string(XML)
    batch = MujocoBatch(model, 2)
    reference = mujoco.MjData(batch.base_model)
    rng = np.random.default_rng(0)
    for d in (batch.datas[0], reference):
        d.qvel[:] = rng.normal(size=model.nv)
        mujoco.mj_step(model, d, 50)
    batch.datas[0].warning[5].number = 2
    batch.reset_data(0)
    mujoco.mj_resetData(model, reference)
    assert not batch.datas[0].warning.number.any() and batch.datas[0].time == 0.0
    for d in (batch.datas[0], reference):
        d.ctrl[:] = (0.3, -0.2)
        mujoco.mj_step(model, d, 100)
    assert np.array_equal(batch.datas[0].qpos, reference.qpos)
    assert np.array_equal(batch.datas[0].qvel, reference.qvel)
    batch.close()


def test_batch_state_rows_split_step_and_instability_after_the_first_step() -> None:
    model = mujoco.MjModel.from_xml_string(XML)
    batch = MujocoBatch(model, 3, num_threads=2)
    reference = mujoco.MjData(batch.base_model)
    for d in (*batch.datas, reference):
        d.qvel[:] = (0.1, 0.2, 0.0, 0.3, -0.1, 0.2, 0.5, -0.4)
    for i in range(3):
        mujoco.mj_step1(batch.models[i], batch.datas[i])  # what a split step expects
        batch.capture(i)
    ctrl = np.array([[0.3, -0.2]] * 3)
    reference.ctrl[:] = ctrl[0]
    for _ in range(4):
        assert not batch.step(ctrl, 5, split=True).any()
        mujoco.mj_step(model, reference, 5)
    d = batch.datas[0]
    assert np.array_equal(d.qpos, reference.qpos) and np.array_equal(d.qvel, reference.qvel)
    # The state rows are the data's time, qpos, qvel and act.
    assert batch.time[0] == d.time == pytest.approx(20 * model.opt.timestep)
    assert np.array_equal(batch.qpos[0], d.qpos) and np.array_equal(batch.qvel[0], d.qvel)
    assert batch.act.shape == (3, 0)
    # Mid-episode: MuJoCo resets a blown-up env (its time goes back), which the batch reports.
    batch.datas[1].qvel[2] = np.inf
    assert batch.step(ctrl, 5, [0, 1]).tolist() == [False, True, False]
    assert batch.time[1] < batch.time[0]
    assert batch.datas[1].warning[mujoco.mjtWarning.mjWARN_BADQVEL].number > 0
    batch.close()
