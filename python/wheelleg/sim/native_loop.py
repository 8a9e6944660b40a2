"""The closed loop in Rust (`wheelleg._native.SilLoop`): what it needs of MuJoCo, found and checked here.

`Simulation.run` hands whole runs to the Rust loop when nothing needs Python per
period (the Rust controller, the ideal bus, no faults, no remote). The Rust side
calls MuJoCo's `mj_step1`/`mj_step2`/`mj_step` from the library the `mujoco` package
loaded, and works on numpy views of mjData's arrays. Two things it reads are not
arrays: `mjData.ncon` and the `mjData.contact` pointer. Their byte offsets are
found here on the MuJoCo build at hand (`contact_layout`), by matching known values
in a scratch mjData, and checked to be unique and read back, so no struct layout is
assumed (mujoco.introspect's field list only bounds the search to the struct); when
that fails the Simulation keeps the Python loop (`NativeLoopUnavailable`).
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wheelleg import motors
from wheelleg.sim import plant as pl

if TYPE_CHECKING:
    from wheelleg.sim.simulation import Simulation

#: sizes of the scalar types that follow `energy` in mjData (the rest are pointers)
_SCALAR_BYTES = {"int": 4, "mjtBool": 1, "mjtByte": 1, "float": 4, "mjtNum": 8, "uint64_t": 8, "size_t": 8, "uintptr_t": 8, "mjtSize": 8}
#: physics steps a scratch copy of the model is run for to find contacts
_CONTACT_SEARCH_STEPS = 400


class NativeLoopUnavailable(RuntimeError):
    """The Rust loop cannot be used with this MuJoCo build or model (the Python loop is used)."""


def library_path() -> str:
    """The MuJoCo shared library the `mujoco` package loaded (inside the package)."""
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[-1]
    raise NativeLoopUnavailable(f"no MuJoCo shared library in {here}")


def _address(array: np.ndarray) -> int:
    return int(array.__array_interface__["data"][0])


def _words(address: int, nbytes: int, dtype) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address, nbytes), dtype=dtype)


def _unique(matches: np.ndarray, what: str) -> int:
    if len(matches) != 1:
        raise NativeLoopUnavailable(f"found {len(matches)} candidates for {what} in mjData (expected one)")
    return int(matches[0])


def _bytes_after_energy() -> int:
    """How many bytes of mjData follow the start of `energy` (its 2 doubles, then the
    pointer block), from mujoco.introspect: the search below stays inside the struct."""
    try:
        from mujoco.introspect import structs
    except ImportError as e:
        raise NativeLoopUnavailable(f"mujoco.introspect is missing ({e}): cannot bound the mjData search") from e
    fields = structs.STRUCTS["mjData"].fields
    names = [f.name for f in fields]
    if "energy" not in names:
        raise NativeLoopUnavailable("mjData has no field 'energy' in this MuJoCo")
    n = 16  # energy[2]
    for f in fields[names.index("energy") + 1 :]:
        if type(f.type).__name__ == "PointerType":
            n += 8
        else:
            size = _SCALAR_BYTES.get(str(f.type))
            if size is None:
                raise NativeLoopUnavailable(f"mjData field {f.name} of type {f.type}: unknown size")
            n += size
    return n


def contact_layout(model: mujoco.MjModel) -> dict[str, int]:
    """Byte offsets of `ncon` and of the `contact` pointer in mjData, and of `geom` and
    `frame` in mjContact with its size, found on a scratch mjData of `model` that has contacts."""
    d = mujoco.MjData(model)
    keys = range(model.nkey) if model.nkey else [None]
    for key in keys:
        if key is None:
            mujoco.mj_resetData(model, d)
        else:
            mujoco.mj_resetDataKeyframe(model, d, key)
        for _ in range(_CONTACT_SEARCH_STEPS):
            mujoco.mj_step(model, d)
            if d.ncon > 0:
                break
        if d.ncon > 0:
            break
    if d.ncon == 0:
        raise NativeLoopUnavailable("the model makes no contacts in a short run: cannot locate mjData.ncon")
    base = d._address
    energy_off = _address(d.energy) - base
    # ncon, ne, nf, nl, nefc: consecutive ints of the "variable sizes" block, before `time`
    ints = _words(base, energy_off, np.int32)
    pattern = np.array([d.ncon, d.ne, d.nf, d.nl, d.nefc], dtype=np.int32)
    hits = np.flatnonzero(np.all([ints[i : len(ints) - 4 + i] == pattern[i] for i in range(5)], axis=0))
    ncon_off = _unique(hits * 4, "ncon")
    # the pointer block after `energy`: qpos's field, then contact's field after it
    tail = _bytes_after_energy() // 8 * 8
    ptrs = _words(base + energy_off, tail, np.uint64)
    # (`buffer` may hold the same address as `qpos`, its first array: qpos is the one followed by qvel)
    qpos_hits = np.flatnonzero((ptrs[:-1] == _address(d.qpos)) & (ptrs[1:] == _address(d.qvel)))
    qpos_word = _unique(qpos_hits, "the qpos pointer")
    c = d.contact
    fields = {name: _address(getattr(c, name)) for name in ("dist", "pos", "frame", "geom")}
    contact_base = min(fields.values())
    after = ptrs[qpos_word:]
    contact_word = qpos_word + _unique(np.flatnonzero(after == contact_base), "the contact pointer")
    layout = {
        "ncon_offset": ncon_off,
        "contact_ptr_offset": energy_off + 8 * contact_word,
        "contact_size": int(c.dist.strides[0]),
        "contact_geom_offset": fields["geom"] - contact_base,
        "contact_frame_offset": fields["frame"] - contact_base,
    }
    check_contact_layout(d, layout)
    return layout


def check_contact_layout(data: mujoco.MjData, layout: dict[str, int]) -> None:
    """The offsets read back what the bindings report for `data` (ncon, and its contacts' geoms)."""
    ncon = ctypes.c_int.from_address(data._address + layout["ncon_offset"]).value
    if ncon != data.ncon:
        raise NativeLoopUnavailable(f"mjData.ncon at offset {layout['ncon_offset']} reads {ncon}, the bindings say {data.ncon}")
    if data.ncon == 0:
        return
    ptr = ctypes.c_uint64.from_address(data._address + layout["contact_ptr_offset"]).value
    geoms = [
        (ctypes.c_int.from_address(ptr + i * layout["contact_size"] + layout["contact_geom_offset"]).value,
         ctypes.c_int.from_address(ptr + i * layout["contact_size"] + layout["contact_geom_offset"] + 4).value)
        for i in range(data.ncon)
    ]  # fmt: skip
    if geoms != [tuple(g) for g in data.contact.geom.tolist()]:
        raise NativeLoopUnavailable("mjData.contact read through the found offsets disagrees with the bindings")


#: contact_layout of this process's MuJoCo build (the offsets depend on the build, not the model)
_found_layout: dict[str, int] | None = None


def build(sim: "Simulation", layout: dict[str, int] | None = None):
    """The `wheelleg.SilLoop` of a Simulation (its model, data and plant configuration)."""
    import wheelleg

    global _found_layout
    m, d, p = sim.model, sim.data, sim.plant
    if layout is None:
        if _found_layout is None:
            _found_layout = contact_layout(m)
        layout = _found_layout
    offsets = layout
    check_contact_layout(d, offsets)
    arrays = {
        "qpos": d.qpos,
        "qvel": d.qvel,
        "ctrl": d.ctrl,
        "sensordata": d.sensordata,
        "xpos": d.xpos.reshape(-1),
        "xmat": d.xmat.reshape(-1),
        "site_xpos": d.site_xpos.reshape(-1),
        "geom_xpos": d.geom_xpos.reshape(-1),
        "xfrc_applied": d.xfrc_applied.reshape(-1),
        "geom_friction": m.geom_friction.reshape(-1),
    }
    for name, a in arrays.items():
        if not np.shares_memory(a, getattr(m if name == "geom_friction" else d, name)):
            raise NativeLoopUnavailable(f"{name} is not a view of MuJoCo's buffer")

    def rows(codec: pl._Codec) -> list[list[float]]:
        cols = [np.broadcast_to(x, codec.lo.shape).ravel() for x in (codec.lo, codec.step, codec.offset, codec.raw_min, codec.raw_max)]
        return np.stack(cols, axis=1).tolist()

    specs = [motors.ACTUATOR_MOTORS[j] for j in pl.MOTOR_JOINTS]
    config = {
        "qadr": p._qadr.tolist(),
        "dadr": p._dadr.tolist(),
        "act": p._act.tolist(),
        "sign": pl.MOTOR_SIGN.tolist(),
        "zero_rad": pl.MOTOR_ZERO_RAD.tolist(),
        "peak_nm": [s.peak_torque_nm for s in specs],
        "droop_nm_per_rad_s": [s.speed_droop_nm_per_rad_s for s in specs],
        "no_load_rad_s": [s.no_load_speed_rad_s for s in specs],
        "feedback_codec": rows(p._feedback_codec),
        "command_codec": rows(p._command_codec),
        "quantise": bool(p.quantise),
        "envelope": bool(p.envelope),
        "quat_adr": p._quat_adr,
        "gyro_adr": p._gyro_adr,
        "acc_adr": p._acc_adr,
        "root_q": sim._root_q,
        "root_v": sim._root_v,
        "wheel_body": sim._wheel_body,
        "wheel_geom": sim._wheel_geom,
        "wheel_friction": [float(sim._default_friction[g, 0]) for g in sim._wheel_geom],
        "gap_b": sim._gap_b,
        "gap_d": sim._gap_d,
        "wheel_radius_m": sim._wheel_radius_m,
        "geom_wheel_side": sim._geom_wheel_side.tolist(),
        "geom_robot": sim._geom_robot.tolist(),
        "obj_body": int(mujoco.mjtObj.mjOBJ_BODY),
        "substeps": sim.substeps,
        "period_s": sim.period_s,
        **offsets,
    }
    return wheelleg._native.SilLoop(library_path(), m._address, d._address, arrays, config)
