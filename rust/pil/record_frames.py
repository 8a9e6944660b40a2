"""Record SIL runs as the PIL input: rust/pil/frames/sil_modes_500hz.bin.

Each segment in rust/pil/segments/*.toml is a scenario (the format of
python/wheelleg/scenarios) run by the SIL (``wheelleg.sim.run_scenario``) with the
core controller wrapped as a Python controller that records, what the controller read (the 28 sensor values
in ``wheelleg.SENSOR_LAYOUT`` order, motor frames, 7 fresh flags) and was asked
(command, dt), every period. Segments are concatenated; the first record of a
segment carries the reset flag (the replay starts a fresh ``Controller``). The
PIL binary replays the records open-loop on the emulated Cortex-M4F; the same
controller code must reproduce the host outputs bit for bit.

Format (little endian):
  header  b"WLPIL\\x02\\x00\\x00", u32 steps, u32 record bytes (140)
  record  28 x f32 sensors, u8 fresh bits (bit d = device d: 6 motors, IMU),
          u8 flags (bit 0 enable, 1 turn_compensation, 2 jump, 3 reset the
          controller before this step), 2 x u8 zero,
          f32 speed_m_s, yaw_rate_rad_s, leg_length_m, pitch_rad, roll_rad, dt_s

Re-record after changing the model, the plant or a segment, not after changing
the controller: any controller version must give the same outputs on both sides.

Run: .venv/bin/python rust/pil/record_frames.py [OUT.bin]
"""

from __future__ import annotations

import struct
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

import wheelleg
from wheelleg.sim.scenario import run_scenario
from wheelleg.sim.simulation import COMMAND_FIELDS

HERE = Path(__file__).resolve().parent
SEGMENTS = sorted((HERE / "segments").glob("*.toml"))
OUT = HERE / "frames" / "sil_modes_500hz.bin"
MAGIC = b"WLPIL\x02\x00\x00"
RECORD = struct.Struct("<28fBB2x6f")
RESET = 8
MODES = ["Disabled", "StandUp", "Balance", "Fallen", "Fault"]
FRAME_FIELDS = ("hip_angle_rad", "hip_velocity_rad_s", "hip_torque_nm", "wheel_angle_rad", "wheel_velocity_rad_s",
                "wheel_torque_nm", "imu_quat_wxyz", "imu_gyro_rad_s", "imu_accel_m_s2")  # fmt: skip
JUMPS = ["Idle", "Crouch", "Thrust", "Retract", "Land", "Recover", "Cooldown"]


class Recorder:
    """The core controller as a Python controller of the SIL (called per period from the
    plant's loop), every step recorded in the PIL's format."""

    def __init__(self, records: list[bytes], seen: Counter) -> None:
        self._inner = wheelleg.Controller()
        self._records, self._seen = records, seen
        self._first = True
        self.telemetry_names = tuple(wheelleg.TELEMETRY_NAMES)
        self._mode, self._jump, self._air = (self.telemetry_names.index(n) for n in ("mode", "jump_state", "airborne"))

    def reset(self) -> None:
        self._inner.reset()
        self._first = True

    def step(self, frame: Any, command: Any, dt: float) -> Any:
        # the Python frame's fields, in order, are wheelleg.SENSOR_LAYOUT
        flat = np.concatenate([np.ravel(getattr(frame, k)) for k in FRAME_FIELDS]).astype(np.float32)
        fresh = np.asarray(frame.fresh, dtype=bool)
        cmd = wheelleg.Command(**{k: getattr(command, k) for k in COMMAND_FIELDS})
        torques, tel = self._inner.step_flat(flat, fresh, cmd, dt)
        bits = sum(1 << i for i, f in enumerate(fresh) if f)
        flags = int(cmd.enable) | int(cmd.turn_compensation) << 1 | int(cmd.jump) << 2 | (RESET if self._first else 0)
        self._first = False
        self._records.append(
            RECORD.pack(
                *flat.tolist(),
                bits,
                flags,
                cmd.speed_m_s,
                cmd.yaw_rate_rad_s,
                cmd.leg_length_m,
                cmd.pitch_rad,
                cmd.roll_rad,
                dt,
            )
        )
        self._seen[MODES[int(tel[self._mode])]] += 1
        self._seen["jump " + JUMPS[int(tel[self._jump])]] += 1
        self._seen["airborne"] += int(tel[self._air] > 0.5)
        self._seen["stale motor frames"] += int(not all(fresh[:6]))
        return torques, tel


def record_segment(path: Path, records: list[bytes]) -> Counter:
    """Runs one segment with the recorder as the SIL's controller."""
    seen: Counter = Counter()
    result = run_scenario(path, seed=0, controller=Recorder(records, seen))
    verdict = "criteria pass" if result.passed else "criteria FAIL"
    print(f"{path.name}: {sum(seen[m] for m in MODES)} periods ({verdict}), {dict(sorted(seen.items()))}")
    return seen


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    records: list[bytes] = []
    total: Counter = Counter()
    for path in SEGMENTS:
        total += record_segment(path, records)
    missing = [m for m in MODES + ["jump " + j for j in JUMPS] + ["airborne", "stale motor frames"] if not total[m]]
    if missing:
        print(f"record_frames: the segments never reach {missing}", file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(MAGIC + struct.pack("<II", len(records), RECORD.size) + b"".join(records))
    print(f"{out}: {len(records)} records of {RECORD.size} bytes from {len(SEGMENTS)} segments")
    return 0


if __name__ == "__main__":
    sys.exit(main())
