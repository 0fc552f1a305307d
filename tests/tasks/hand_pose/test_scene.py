"""The composed hand of the pose/reach tasks against MyoSuite's ``hand_pose`` recipe."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from curriculum_rl.envs.mujoco_batch import muscle_ctrl
from curriculum_rl_tasks.hand_pose.scene import compile_hand_pose
from curriculum_rl_tasks.myohand import hand_spec

# MyoSuite 3.0.0 core/model_recipes.py `_calibrate_compose_hand_root`: the pose it gives the
# root of myo-sim's arm-pruned hand (myo-sim 0.2.3 ships no myohand_r.xml, so the recipe composes).
MYOSUITE_ROOT_POS = (-0.02525155, 0.07146933, 1.39249298)
MYOSUITE_ROOT_QUAT = (0.52167746, 0.46981366, -0.47875126, -0.52718591)


def _myosuite_hand() -> mujoco.MjModel:
    from myo_sim.build.compose import build_right_hand_from_arm_spec

    spec = build_right_hand_from_arm_spec()
    root = spec.body("myoarm_r_root")
    root.pos, root.quat = list(MYOSUITE_ROOT_POS), list(MYOSUITE_ROOT_QUAT)
    return hand_spec.compile_spec(spec)


def test_scene_basics() -> None:
    scene = compile_hand_pose()
    m = scene.model
    assert (m.nq, m.nv, m.nu, m.na) == (23, 23, 39, 39)
    assert m.opt.timestep == 0.002 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert [m.joint(j).name for j in range(23)] == list(hand_spec.JOINT_NAMES)
    assert [m.actuator(a).name for a in range(39)] == list(hand_spec.ACTUATOR_NAMES)
    assert not (m.geom_contype.any() or m.geom_conaffinity.any()) and m.npair == 0
    assert not m.qpos0.any()  # rest = the open hand, all joints 0
    assert compile_hand_pose() is scene  # cached


def test_composed_hand_matches_myosuite_recipe() -> None:
    ours, ref = compile_hand_pose().model, _myosuite_hand()
    d, r = mujoco.MjData(ours), mujoco.MjData(ref)
    mujoco.mj_kinematics(ours, d)
    mujoco.mj_kinematics(ref, r)
    for tip in hand_spec.TIP_SITES:
        want = r.site_xpos[ref.site(tip).id]
        assert d.site_xpos[ours.site(tip).id] == pytest.approx(want, abs=3e-5)
    for field in ("jnt_range", "dof_damping", "dof_armature", "actuator_gainprm",
                  "actuator_biasprm", "actuator_dynprm", "actuator_lengthrange"):  # fmt: skip
        assert np.allclose(getattr(ours, field), getattr(ref, field)), field
    # Same dynamics: random muscle excitations from the same state, 300 substeps.
    rng = np.random.default_rng(0)
    q0 = rng.uniform(ours.jnt_range[:, 0], ours.jnt_range[:, 1])
    d.qpos[:] = r.qpos[:] = q0
    for _ in range(30):
        d.ctrl[:] = r.ctrl[:] = muscle_ctrl(rng.uniform(-1, 1, 39))
        mujoco.mj_step(ours, d, 10)
        mujoco.mj_step(ref, r, 10)
    assert d.qpos == pytest.approx(r.qpos, abs=1e-4)
    assert r.ncon == 0  # MyoSuite's composed hand never touches anything either


def test_none_collision_mode_adds_to_the_others() -> None:
    assert hand_spec.COLLISION_MODES == ("legacy", "myosim", "palm", "none")
    spec = hand_spec.build_hand_spec(
        hand_spec.HandOptions(collision="none", legacy_placement=False)
    )
    m = hand_spec.compile_spec(spec)
    assert not (m.geom_contype.any() or m.geom_conaffinity.any()) and m.npair == 0
    assert hand_spec.COMPOSED.collision == "none" and hand_spec.COMPOSED.inertia_floor is None
