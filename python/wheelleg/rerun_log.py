"""A rerun recording (.rrd) of a run: the robot in 3-D and the Log's time series on one timeline.

Needs the optional extra ``pip install "wheelleg[rerun]"`` (rerun-sdk ≥ 0.23, the
columnar API). Every robot geom (boxes, cylinders, capsules, spheres) is logged
once as a static shape and then moved by a world transform per frame, from
the poses `wheelleg.replay` rebuilds out of the Log (~30 frames per simulated
second); the plots take every row. Open with ``rerun out.rrd``.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from wheelleg import model as wm
from wheelleg.replay import Replayer
from wheelleg.sim.log import Log
from wheelleg.video import frame_rows

TIMELINE = "sim_time"


def _series(log: Log) -> dict[str, np.ndarray]:
    """Plot entity → (n,) values, SI units (angles in deg for reading)."""
    deg = 180.0 / math.pi
    s = {
        "plots/pitch_deg/truth": log["truth_phi_rad"] * deg,
        "plots/roll_deg/truth": log["truth_roll_rad"] * deg,
        "plots/yaw_rate_rad_s/truth": log["truth_ang_vel_rad_s"][:, 2],
        "plots/yaw_rate_rad_s/command": log.command("yaw_rate_rad_s"),
        "plots/speed_m_s/truth": log["truth_forward_vel_m_s"],
        "plots/speed_m_s/command": log.command("speed_m_s"),
        "plots/support_n/truth_left": log["truth_normal_force_n"][:, 0],
        "plots/support_n/truth_right": log["truth_normal_force_n"][:, 1],
    }
    tel = set(log.telemetry_names)
    for name, key in (
        ("plots/l0_m/left", "l0_m_l"),
        ("plots/l0_m/right", "l0_m_r"),
        ("plots/speed_m_s/estimate", "v_est_m_s"),
        ("plots/support_n/estimate_left", "support_n_l"),
        ("plots/support_n/estimate_right", "support_n_r"),
        ("plots/mode", "mode"),
    ):
        if key in tel:
            s[name] = log.telemetry(key).astype(float)
    for i, name in enumerate(("hip_LA", "hip_LE", "hip_RA", "hip_RE", "wheel_L", "wheel_R")):
        s[f"plots/torque_nm/{name}"] = log["torque_applied_nm"][:, i]
    return s


def _shape(rr, model: mujoco.MjModel, g: int):
    size = model.geom_size[g]
    rgba = (np.clip(model.geom_rgba[g], 0.0, 1.0) * 255).astype(np.uint8)
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[rgba], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], colors=[rgba], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2.0 * size[1]], radii=[size[0]], translations=[[0.0, 0.0, -size[1]]], colors=[rgba])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[rgba], fill_mode="solid")
    return None  # planes and meshes of the scene are not drawn


def write_rrd(log: Log, path: str | Path, scene: str | Path | None = None, fps: float = 30.0) -> Path:
    """Write the recording of `log` to `path` (.rrd); returns the path. Raises ImportError without rerun-sdk."""
    import rerun as rr

    model = wm.load(scene if scene is not None else str(log.meta.get("scene", "scene.xml")))
    data = mujoco.MjData(model)
    replay = Replayer(model)
    qpos = replay.qpos(log)
    rows, _ = frame_rows(log, fps)
    robot_root = int(model.body_rootid[model.body("base").id])
    geoms = [g for g in range(model.ngeom) if int(model.body_rootid[model.geom_bodyid[g]]) == robot_root]

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("wheelleg", recording_id=str(log.meta.get("scenario", "run")))
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/ground", rr.Boxes3D(half_sizes=[[2.0, 2.0, 0.0005]], centers=[[0.0, 0.0, -0.0005]]), static=True)
    names = {}
    for g in geoms:
        shape = _shape(rr, model, g)
        if shape is not None:
            names[g] = f"world/robot/{model.geom(g).name or f'geom_{g}'}"
            rec.log(names[g], shape, static=True)
    pos = np.zeros((len(rows), len(names), 3))
    mat = np.zeros((len(rows), len(names), 3, 3))
    for i, row in enumerate(rows):
        replay.pose(data, qpos[row])
        for j, g in enumerate(names):
            pos[i, j] = data.geom_xpos[g]
            mat[i, j] = data.geom_xmat[g].reshape(3, 3)
    frame_times = rr.TimeColumn(TIMELINE, duration=log.time_s[rows])
    for j, entity in enumerate(names.values()):
        rec.send_columns(entity, indexes=[frame_times], columns=rr.Transform3D.columns(translation=pos[:, j], mat3x3=mat[:, j]))
    times = rr.TimeColumn(TIMELINE, duration=log.time_s)
    for entity, values in _series(log).items():
        rec.send_columns(entity, indexes=[times], columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))
    rec.flush()
    rec.disconnect()
    return path
