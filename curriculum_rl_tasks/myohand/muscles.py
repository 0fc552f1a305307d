"""The muscle state of a MyoHand simulator: the ``proprio`` observation's head."""

from __future__ import annotations

import mujoco
import numpy as np


def read_muscles(
    model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray, after_step1: bool = False
) -> None:
    """Muscle lengths (m), velocities (m/s) and forces (N) at ``data``'s state into ``out[3, nu]``.

    Recomputes the position, tendon, transmission and velocity stages, since the values
    ``mj_step`` leaves behind are one substep old -- unless ``after_step1`` (``mj_step1`` ran on
    the current state, as after ``MujocoBatch``'s split step) -- and then the actuation stage.
    """
    if not after_step1:
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        mujoco.mj_fwdVelocity(model, data)
    mujoco.mj_fwdActuation(model, data)
    out[0] = data.actuator_length
    out[1] = data.actuator_velocity
    out[2] = data.actuator_force
