"""The core's batched closed loop against MuJoCo on the same arm and control law.

MuJoCo (``pip install mujoco``, as ``make bench`` does) loads the installed URDF (its
inertials and joint damping: the simulator's model) and rolls N copies of the arm in one
model out on one thread, each step with the torque of the core's computed-torque law held
over it (``qfrc_applied``), MuJoCo's default semi-implicit Euler at dt = 1 ms, contacts off
(the core has none). The core
steps the same N arms with the fleet's ``CompiledLoop`` (the same law, held per step, RKAM;
one call per 10 steps, as the fleet's 100 Hz ticks at 1 kHz) and, for reference, numpy's
batched ``closed_loop_step``. All track the same fixed set-points. Prints arm-steps per
second of each at 10, 100, 1 000 and 10 000 arms and the ratios to MuJoCo. Target
(issue 13): the core at least as fast as MuJoCo at 100 arms.
"""

from __future__ import annotations

import re
import time

import mujoco
import numpy as np

from scara_ros.core.params import config_path, load_params_file
from scara_ros.core.physics.compiled_loop import CompiledLoop
from scara_ros.core.physics.computed_torque import (
    ComputedTorqueGains,
    closed_loop_step,
    computed_torque,
)
from scara_ros.core.physics.dynamics import load_dynamics
from scara_ros.core.sample import JointSample
from scara_ros.core.urdf import installed_urdf

ARM_COUNTS = (10, 100, 1_000, 10_000)
DT = 0.001
ARM_STEPS = 200_000  # per measurement: enough steps for a stable rate at every count
STEPS_PER_CALL = 10  # the compiled loop's steps per call: a fleet tick
HOME = np.array([0.0, 0.5, 0.1, 0.0])  # rad, rad, m, rad
SET_POINT_OFFSET = np.array([0.05, -0.05, 0.01, 0.1])


def arm_urdf() -> str:
    """The installed URDF, its point masses given the lateral inertia MuJoCo insists on.

    All the arm's joint axes are vertical, so only izz enters its joint-space dynamics;
    ixx = iyy = izz / 2 (a thin disc) satisfies MuJoCo's triangle inequality.
    """

    def lateral(match: re.Match) -> str:
        izz = max(float(match.group(1)), 2e-9)
        return f'ixx="{izz / 2}" ixy="0.0" ixz="0.0" iyy="{izz / 2}" iyz="0.0" izz="{izz}"'

    pattern = r'ixx="0\.0" ixy="0\.0" ixz="0\.0" iyy="0\.0" iyz="0\.0" izz="([^"]+)"'
    return re.sub(pattern, lateral, installed_urdf())


def mujoco_fleet(count: int) -> mujoco.MjModel:
    """``count`` copies of the arm side by side in one model, dt = 1 ms (the copies written
    as MJCF: MjSpec's attach grows quadratically, minutes for 10 000 arms)."""
    arm = mujoco.MjSpec.from_string(arm_urdf())
    arm.compile()
    xml = arm.to_xml()
    body = xml[xml.index("<body") : xml.rindex("</body>") + len("</body>")]
    copies = []
    for index in range(count):
        x, y = 2.5 * (index % 100), 2.5 * (index // 100)
        copy = body.replace('name="', f'name="arm{index}_')
        copies.append(copy.replace("<body ", f'<body pos="{x} {y} 0" ', 1))
    xml = xml.replace("<worldbody>", f'<size memory="{count // 10 + 10}M"/>\n<worldbody>', 1)
    model = mujoco.MjModel.from_xml_string(xml.replace(body, "\n".join(copies)))
    model.opt.timestep = DT
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # the core has no contacts
    return model


def mujoco_rate(count: int, dynamics, gains, reference: JointSample) -> float:
    """Arm-steps per second of MuJoCo with the core's torque law held over each step."""
    model = mujoco_fleet(count)
    data = mujoco.MjData(model)
    data.qpos[:] = np.tile(HOME, count)
    steps = max(ARM_STEPS // count, 20)
    start = time.perf_counter()
    for _ in range(steps):
        q, qd = data.qpos.reshape(count, 4), data.qvel.reshape(count, 4)
        data.qfrc_applied[:] = computed_torque(dynamics, gains, reference, q, qd).ravel()
        mujoco.mj_step(model, data)
    return count * steps / (time.perf_counter() - start)


def numpy_rate(count: int, dynamics, gains, reference: JointSample) -> float:
    """Arm-steps per second of numpy's batched closed loop (RKAM), one call per step."""
    q, qd = np.tile(HOME, (count, 1)), np.zeros((count, 4))
    steps = max(ARM_STEPS // count, 20)
    start = time.perf_counter()
    for _ in range(steps):
        q, qd, _ = closed_loop_step(dynamics, gains, reference, q, qd, DT)
    return count * steps / (time.perf_counter() - start)


def compiled_rate(count: int, dynamics, gains, reference: JointSample) -> float:
    """Arm-steps per second of the fleet's compiled closed loop (RKAM), a tick per call."""
    loop = CompiledLoop.prepared(dynamics, gains, "rkam")
    q, qd = np.tile(HOME, (count, 1)), np.zeros((count, 4))
    held = np.stack([reference.position, reference.velocity, reference.acceleration], axis=1)
    references = np.repeat(held[None], STEPS_PER_CALL, axis=0)  # (steps, count, 3, 4)
    calls = max(ARM_STEPS // (count * STEPS_PER_CALL), 20)
    start = time.perf_counter()
    for _ in range(calls):
        q, qd, _, _ = loop.run(references, q, qd, DT)
    return count * calls * STEPS_PER_CALL / (time.perf_counter() - start)


def main() -> None:
    dynamics = load_dynamics()
    gains = ComputedTorqueGains.from_params(load_params_file(config_path("dynamics.yaml")))
    print(f"arm-steps per second, dt = {DT * 1e3:g} ms, torque held per step")
    for count in ARM_COUNTS:
        target = np.tile(HOME + SET_POINT_OFFSET, (count, 1))
        reference = JointSample(target, np.zeros_like(target), np.zeros_like(target))
        compiled = compiled_rate(count, dynamics, gains, reference)
        batched = numpy_rate(count, dynamics, gains, reference)
        theirs = mujoco_rate(count, dynamics, gains, reference)
        print(
            f"  {count:6d} arms: compiled {compiled / 1e6:6.3f} M, numpy {batched / 1e6:6.3f} M,"
            f" MuJoCo {theirs / 1e6:6.3f} M: compiled / MuJoCo = {compiled / theirs:.2f},"
            f" numpy / MuJoCo = {batched / theirs:.2f}"
        )


if __name__ == "__main__":
    main()
