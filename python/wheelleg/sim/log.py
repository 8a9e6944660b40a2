"""The record of a simulation run: named numpy arrays, one row per control period."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

TELEMETRY_PREFIX = "tel_"
COMMAND_PREFIX = "cmd_"
META_PREFIX = "meta_"


class Log:
    """Named arrays of one run, sampled once per control period (row k at ``time_s[k]``).

    Truth (from MuJoCo, never seen by the controller), sampled at the control instant:

    - ``time_s`` (n,): simulation time, s
    - ``truth_pos_m`` (n, 3): base origin in the world, m
    - ``truth_quat_wxyz`` (n, 4): base attitude body → world
    - ``truth_roll_rad``, ``truth_pitch_rad``, ``truth_yaw_rad`` (n,): Z-Y-X Euler angles
      of the base (pitch about +y, positive nose **down**; roll positive left side up)
    - ``truth_phi_rad`` (n,): seed body pitch φ = −pitch, positive nose up
    - ``truth_vel_m_s`` (n, 3): base linear velocity, world frame, m/s
    - ``truth_ang_vel_rad_s`` (n, 3): base angular velocity, body frame, rad/s
    - ``truth_forward_vel_m_s`` (n,): base velocity along the heading (body x projected on the ground plane), m/s
    - ``truth_wheel_forward_vel_m_s`` (n, 2): wheel-centre velocity along the heading, left, right, m/s
    - ``truth_wheel_slip_m_s`` (n, 2): wheel-centre forward velocity minus radius × wheel spin (0 when rolling), m/s
    - ``truth_normal_force_n`` (n, 2): contact normal force on each wheel, left, right, N
    - ``truth_loop_gap_m`` (n, 2): five-bar loop opening at the axle, left, right, m
    - ``truth_wheel_z_m`` (n, 2): wheel-centre height in the world, left, right, m
    - ``truth_body_ground_contact`` (n,): 1.0 when a robot geom other than a wheel
      touches an upward-facing surface (|normal z| > 0.5), else 0.0
    - ``truth_body_any_contact`` (n,): 1.0 when a robot geom other than a wheel
      touches anything outside the robot, any surface (a wall, an edge's face), else 0.0

    What the controller saw and did:

    - ``sensor_motor_angle_rad``, ``sensor_motor_velocity_rad_s``, ``sensor_motor_torque_nm`` (n, 6):
      motor-frame readings, order hips L-A, L-E, R-A, R-E, wheels L, R; the torque is what the motor
      reports of the last physics step's applied torque (with a PlantModel: through its reading gain and
      offset — the truth stays in ``torque_applied_nm``)
    - ``sensor_imu_quat_wxyz`` (n, 4), ``sensor_imu_gyro_rad_s`` (n, 3), ``sensor_imu_accel_m_s2`` (n, 3)
    - ``sensor_fresh`` (n, 7): the freshness flags the controller got (6 motors, then the IMU), 1.0 = fresh
    - ``fault_injected`` (n,): bitmask of the faults in force (see `Simulation`'s docstring)
    - ``remote_link`` (n,): the emulated remote's link, 0 online / 1 holding / 2 released; NaN without a remote
    - ``torque_cmd_nm`` (n, 6): the controller's motor-frame torques this period, N·m
    - ``torque_applied_nm`` (n, 6): motor-frame torques acting after latency, the current loop, the
      envelope, the motor strength and the gearbox's backlash, N·m, during the period's first physics step
    - ``plant_<name>``: the modelled parts' state (`wheelleg._native.PLANT_COLUMNS`; NaN where a model is
      off): ``plant_battery_voltage_v``, ``plant_battery_current_a``, ``plant_battery_soc`` (n,),
      ``plant_motor_current_a`` (n, 6), ``plant_hip_temperature_c`` and ``plant_hip_over_temperature``
      (n, 4), ``plant_can_load`` (n, 2: CAN1, CAN2, measured since reset), ``plant_wheel_temperature_c``
      and ``plant_wheel_over_temperature`` (n, 2)
    - ``tel_<name>`` (n,): controller telemetry, one array per `wheelleg.TELEMETRY_NAMES` entry
    - ``cmd_<field>`` (n,): the command in force (booleans as 0.0/1.0), one per Command field

    Run description: ``meta_<key>`` 0-d arrays in the npz (scene, seed, control_hz, ...),
    available as `Log.meta`.
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], meta: Mapping[str, object] | None = None):
        if "time_s" not in arrays:
            raise ValueError("a Log needs a 'time_s' array")
        n = len(arrays["time_s"])
        for name, a in arrays.items():
            if len(a) != n:
                raise ValueError(f"Log array {name!r} has {len(a)} rows, time_s has {n}")
        self._arrays = dict(arrays)
        self.meta = dict(meta or {})

    # -- access ----------------------------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._arrays[name]
        except KeyError:
            raise KeyError(f"no array {name!r} in the log; have: {', '.join(sorted(self._arrays))}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._arrays

    def __len__(self) -> int:
        return len(self._arrays["time_s"])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._arrays)

    @property
    def time_s(self) -> np.ndarray:
        return self._arrays["time_s"]

    @property
    def telemetry_names(self) -> tuple[str, ...]:
        return tuple(n[len(TELEMETRY_PREFIX) :] for n in self._arrays if n.startswith(TELEMETRY_PREFIX))

    def telemetry(self, name: str) -> np.ndarray:
        """Controller telemetry entry `name` (as in wheelleg.TELEMETRY_NAMES)."""
        key = TELEMETRY_PREFIX + name
        if key not in self._arrays:
            raise KeyError(f"no telemetry {name!r} in the log; have: {', '.join(self.telemetry_names) or 'none'}")
        return self._arrays[key]

    def command(self, field: str) -> np.ndarray:
        return self[COMMAND_PREFIX + field]

    def window(self, t0_s: float, t1_s: float) -> np.ndarray:
        """Boolean mask of the rows with t0_s ≤ time_s ≤ t1_s (1 ns tolerance for float times)."""
        t = self.time_s
        return (t >= t0_s - 1e-9) & (t <= t1_s + 1e-9)

    # -- files -----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write a compressed .npz (arrays by name, meta as ``meta_<key>`` 0-d arrays); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload: dict[str, Any] = dict(self._arrays)
        payload.update({META_PREFIX + k: np.asarray(v) for k, v in self.meta.items()})
        np.savez_compressed(path, **payload)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> Log:
        """Read a Log written by `save` (.npz) or streamed by `LogStream` (.arrow)."""
        if Path(path).suffix == ARROW_SUFFIX:
            return _load_arrow(Path(path))
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if not k.startswith(META_PREFIX)}
            meta = {k[len(META_PREFIX) :]: z[k].item() for k in z.files if k.startswith(META_PREFIX)}
        return cls(arrays, meta)

    @classmethod
    def concat(cls, logs: Iterable[Log]) -> Log:
        """One Log from consecutive runs of the same simulation (same names); meta of the first."""
        logs = [lg for lg in logs]
        if not logs:
            raise ValueError("Log.concat needs at least one log")
        names = logs[0].names
        for lg in logs[1:]:
            if lg.names != names:
                raise ValueError("Log.concat: logs have different arrays")
        return cls({n: np.concatenate([lg[n] for lg in logs]) for n in names}, logs[0].meta)


# -- streaming -----------------------------------------------------------------------------
ARROW_SUFFIX = ".arrow"
_META_KEY = b"wheelleg_meta"


class LogStream:
    """Writes a run's Logs to an Arrow IPC file as they come, so a run of any length keeps
    constant memory (`Simulation.run_streamed`); `Log.load` reads the file back.

    every: keep one row in `every` (by row index since the stream opened); columns: the
    array names to keep (``time_s`` always), None for all. Needs pyarrow (extra ``stream``).
    """

    def __init__(self, path: str | Path, *, every: int = 1, columns: Iterable[str] | None = None) -> None:
        import pyarrow as pa  # optional: only streaming needs it

        if int(every) != every or every < 1:
            raise ValueError(f"every must be a whole number >= 1, got {every!r}")
        self.path = Path(path)
        if self.path.suffix != ARROW_SUFFIX:
            raise ValueError(f"a streamed log is an Arrow IPC file ending in {ARROW_SUFFIX}, got {self.path}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._pa = pa
        self.every = int(every)
        self.columns = None if columns is None else {"time_s", *columns}
        self.rows_seen = 0
        self.rows_written = 0
        self._writer: Any = None
        self._names: tuple[str, ...] | None = None

    def write(self, log: Log) -> None:
        """Append a Log's rows (decimated, columns selected)."""
        pa = self._pa
        keep = (self.rows_seen + np.arange(len(log))) % self.every == 0
        self.rows_seen += len(log)
        names = tuple(n for n in log.names if self.columns is None or n in self.columns)
        if self.columns is not None and (missing := self.columns.difference(log.names)):
            raise KeyError(f"LogStream columns not in the log: {', '.join(sorted(missing))}")
        if self._names is not None and names != self._names:
            raise ValueError(f"{self.path}: a log with other arrays than the stream's first")
        arrays = []
        for n in names:
            a = np.ascontiguousarray(log[n][keep])
            flat = pa.array(a.reshape(-1))
            arrays.append(flat if a.ndim == 1 else pa.FixedSizeListArray.from_arrays(flat, int(np.prod(a.shape[1:]))))
        batch = pa.RecordBatch.from_arrays(arrays, names=list(names))
        if self._writer is None:
            schema = batch.schema.with_metadata({_META_KEY: json.dumps(log.meta, default=str).encode()})
            self._writer = pa.ipc.new_file(str(self.path), schema)
            self._names = names
        self._writer.write_batch(batch)
        self.rows_written += int(keep.sum())

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> LogStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _load_arrow(path: Path) -> Log:
    import pyarrow as pa

    with pa.memory_map(str(path)) as source:
        table = pa.ipc.open_file(source).read_all()
    meta = json.loads(table.schema.metadata.get(_META_KEY, b"{}"))
    arrays: dict[str, np.ndarray] = {}
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(col.type):
            arrays[name] = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), col.type.list_size)
        else:
            arrays[name] = col.to_numpy(zero_copy_only=False)
    return Log(arrays, meta)
