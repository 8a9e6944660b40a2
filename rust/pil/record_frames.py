"""Record a closed-loop SIL run as the PIL input: rust/pil/frames/sil_1s_500hz.bin.

The robot (models/scene.xml, keyframe "standing") is driven by ``wheelleg.Controller``
at 500 Hz for 1 s with a command timeline (disabled -> enable/stand-up -> drive ->
drive and turn). Each period records what the controller read and was asked:
the 28 sensor values in ``wheelleg.SENSOR_LAYOUT`` order (motor frames, as the
hardware reports them), the 7 fresh flags, the command and dt. The PIL binary
replays the records open-loop on the emulated Cortex-M4F; the same controller
code must reproduce the host outputs.

Format (little endian):
  header  b"WLPIL\\x01\\x00\\x00", u32 steps, u32 record bytes (140)
  record  28 x f32 sensors, u8 fresh bits (bit d = device d: 6 motors, IMU),
          u8 flags (bit 0 enable, 1 turn_compensation, 2 jump), 2 x u8 zero,
          f32 speed_m_s, yaw_rate_rad_s, leg_length_m, pitch_rad, roll_rad, dt_s

Run: /work/venv/bin/python rust/pil/record_frames.py  (needs mujoco and wheelleg)
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import mujoco
import numpy as np

import wheelleg
from wheelleg import model as wm
from wheelleg import motors as wmot

HZ = 500
DURATION_S = 1.0
OUT = Path(__file__).resolve().parent / "frames" / "sil_1s_500hz.bin"
MAGIC = b"WLPIL\x01\x00\x00"
RECORD = struct.Struct("<28fBB2x6f")
# Motor frames of docs/conventions.md (what the hardware reports).
SIGN = np.array([1, 1, -1, -1, 1, -1.0])
ZERO = np.array([0, 0, 0.3, -0.3, 0, 0.0])
JOINTS = ["left_hip_a", "left_hip_e", "right_hip_a", "right_hip_e", "left_wheel", "right_wheel"]


def command_at(t: float) -> wheelleg.Command:
    """The timeline: disabled, enable (stand-up -> balance), drive, drive + turn."""
    if t < 0.05:
        return wheelleg.Command(enable=False)
    if t < 0.4:
        return wheelleg.Command(enable=True)
    if t < 0.7:
        return wheelleg.Command(enable=True, speed_m_s=0.5, leg_length_m=0.2)
    return wheelleg.Command(enable=True, speed_m_s=0.5, yaw_rate_rad_s=1.0, leg_length_m=0.2, roll_rad=0.02)


def fresh_at(k: int) -> np.ndarray:
    """All devices fresh, except a dropped hip frame every 37 periods and a
    dropped IMU sample every 53 (exercises the last-good-data path)."""
    fresh = np.ones(7, bool)
    if k % 37 == 36:
        fresh[1] = False
    if k % 53 == 52:
        fresh[6] = False
    return fresh


def main() -> int:
    m = wm.load("scene.xml")
    d = mujoco.MjData(m)
    robot = wm.Robot(m)
    robot.reset(d, "standing")
    mujoco.mj_forward(m, d)
    controller = wheelleg.Controller()
    n_sub = int(round(1 / (HZ * m.opt.timestep)))
    dt = n_sub * m.opt.timestep
    specs = [wmot.ACTUATOR_MOTORS[j] for j in JOINTS]
    tau = np.zeros(6)
    records = []
    modes = set()
    for k in range(int(round(DURATION_S / dt))):
        t = k * dt
        q = np.array([robot.joint_pos_rad(d, j) for j in JOINTS])
        qd = np.array([robot.joint_vel_rad_s(d, j) for j in JOINTS])
        quat = robot.sensor(d, "imu_quat")
        gyro = robot.sensor(d, "imu_gyro")
        acc = robot.sensor(d, "imu_acc")
        vals = np.concatenate(
            [(SIGN * q + ZERO)[:4], (SIGN * qd)[:4], (SIGN * tau)[:4], (SIGN * q)[4:], (SIGN * qd)[4:], (SIGN * tau)[4:], quat, gyro, acc]
        ).astype(np.float32)
        fresh = fresh_at(k)
        cmd = command_at(t)
        torques, _ = controller.step_flat(vals, fresh, cmd, dt)
        modes.add(controller.mode)
        bits = sum(1 << i for i, f in enumerate(fresh) if f)
        flags = int(cmd.enable) | int(cmd.turn_compensation) << 1 | int(cmd.jump) << 2
        records.append(
            RECORD.pack(*vals.tolist(), bits, flags, cmd.speed_m_s, cmd.yaw_rate_rad_s, cmd.leg_length_m, cmd.pitch_rad, cmd.roll_rad, dt)
        )
        tau = SIGN * torques  # joint frame
        for _ in range(n_sub):
            for i, j in enumerate(JOINTS):
                robot.set_ctrl(d, j, float(specs[i].limit(tau[i], robot.joint_vel_rad_s(d, j))))
            mujoco.mj_step(m, d)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_bytes(MAGIC + struct.pack("<II", len(records), RECORD.size) + b"".join(records))
    print(f"{OUT}: {len(records)} records of {RECORD.size} bytes, dt {dt} s, modes seen {sorted(modes)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
