"""Generate the wheelleg MJCF files from models/params.toml.

Usage:  python models/generate.py [OUTPUT_DIR] [--params PARAMS.toml]   (default: the models/ folder)

A bad parameter (wheelleg.robot_params checks every key) prints one line naming the file,
the key, the value and the valid range, writes nothing and exits 2.

The robot is built at the reference pose qpos = 0: both thighs at the mechanical
stop, shanks placed by solving the five-bar, so every `connect` anchor already
coincides and the loops start closed. Keyframes are computed here from the same
closed-form five-bar (docs/conventions.md, leg plane section).
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from dataclasses import dataclass
from pathlib import Path

from wheelleg.robot_params import ParamError, check_leg_range, leg_reach_m  # noqa: F401  (re-exported for callers)
from wheelleg.robot_params import load_params as _load_validated

HERE = Path(__file__).resolve().parent
COMMAND = "python models/generate.py"
SIDES = (("left", 1.0), ("right", -1.0))

# ---------------------------------------------------------------------------
# parameters and five-bar kinematics


def load_params(path: Path = HERE / "params.toml") -> dict:
    """params.toml, validated (wheelleg.robot_params): a bad value raises ParamError naming file and key."""
    return _load_validated(path)


@dataclass(frozen=True)
class LegPose:
    """Five-bar solution in the leg plane (x forward, y down, hip A at the origin), metres/radians."""

    phi1: float
    phi4: float
    phi2: float
    phi3: float
    b: tuple[float, float]
    d: tuple[float, float]
    c: tuple[float, float]
    l0: float
    phi0: float


def five_bar(g: dict, phi1: float, phi4: float) -> LegPose:
    """Seed forward kinematics (eq. 2.2 branch, C below the hips)."""
    l1, l2, l3, l4, l5 = g["l1_m"], g["l2_m"], g["l3_m"], g["l4_m"], g["l5_m"]
    bx, by = l1 * math.cos(phi1), l1 * math.sin(phi1)
    dx, dy = l5 + l4 * math.cos(phi4), l4 * math.sin(phi4)
    a0 = 2.0 * l2 * (dx - bx)
    b0 = 2.0 * l2 * (dy - by)
    bd2 = (dx - bx) ** 2 + (dy - by) ** 2
    c0 = l2 * l2 + bd2 - l3 * l3
    disc = a0 * a0 + b0 * b0 - c0 * c0
    if disc < 0.0:
        raise ValueError(f"unreachable five-bar pose phi1={phi1}, phi4={phi4}")
    phi2 = 2.0 * math.atan2(b0 + math.sqrt(disc), a0 + c0)
    cx, cy = bx + l2 * math.cos(phi2), by + l2 * math.sin(phi2)
    phi3 = math.atan2(cy - dy, cx - dx)
    l0 = math.hypot(cx - l5 / 2.0, cy)
    phi0 = math.atan2(cy, cx - l5 / 2.0)
    return LegPose(phi1, phi4, phi2, phi3, (bx, by), (dx, dy), (cx, cy), l0, phi0)


def hip_angles(g: dict, q_hip_a: float, q_hip_e: float) -> tuple[float, float]:
    """(phi1, phi4) from the MJCF hip joint positions (docs/conventions.md)."""
    stop = g["thigh_stop_rad"]
    return math.pi - (stop + q_hip_a), stop + q_hip_e


def leg_qpos(g: dict, q_hip_a: float, q_hip_e: float) -> tuple[float, float]:
    """Knee joint positions (q_knee_b, q_knee_d) that close the loop for given hip qpos."""
    ref = five_bar(g, *hip_angles(g, 0.0, 0.0))
    pose = five_bar(g, *hip_angles(g, q_hip_a, q_hip_e))
    # hip A turns about -y (subtracts from plane angles), hip E and knees about +y.
    q_b = _wrap(pose.phi2 - ref.phi2 + q_hip_a)
    q_d = _wrap(pose.phi3 - ref.phi3 - q_hip_e)
    return q_b, q_d


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def to_body(g: dict, p: tuple[float, float], side_y: float) -> tuple[float, float, float]:
    """Leg-plane point -> base frame (origin at the hip-line midpoint, x fwd, z up)."""
    return (p[0] - g["l5_m"] / 2.0, side_y, -p[1])


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


# ---------------------------------------------------------------------------
# poses for the keyframes


def leg_com_x(p: dict, pose: LegPose) -> float:
    """Mass-weighted sum of x (leg plane) over one leg and its wheel, kg*m."""
    g, leg = p["geometry"], p["leg"]
    a, e = (0.0, 0.0), (g["l5_m"], 0.0)
    mid = lambda u, v: (u[0] + v[0]) / 2.0  # noqa: E731  capsule CoM at its midpoint
    return (
        leg["thigh_mass_kg"] * (mid(a, pose.b) + mid(e, pose.d))
        + leg["shank_mass_kg"] * (mid(pose.b, pose.c) + mid(pose.d, pose.c))
        + (leg["wheel_motor_mass_kg"] + p["wheel"]["mass_kg"]) * pose.c[0]
    )


def total_mass(p: dict) -> float:
    leg = p["leg"]
    one_leg = 2 * leg["thigh_mass_kg"] + 2 * leg["shank_mass_kg"] + leg["wheel_motor_mass_kg"]
    return p["body"]["mass_kg"] + 2 * (one_leg + p["wheel"]["mass_kg"])


def standing_hips(p: dict) -> tuple[float, float]:
    """Hip qpos with L0 = standing_l0_m and the robot CoM above the wheel axles (body level).

    Newton on (L0 - target, CoM_x - C_x) with finite-difference Jacobian.
    """
    g = p["geometry"]
    target = p["keyframe"]["standing_l0_m"]
    m_tot = total_mass(p)
    body_x = p["body"]["centre_m"][0] + g["l5_m"] / 2.0  # in leg-plane x

    def residual(q):
        pose = five_bar(g, *hip_angles(g, *q))
        com = (p["body"]["mass_kg"] * body_x + 2.0 * leg_com_x(p, pose)) / m_tot
        return (pose.l0 - target, com - pose.c[0])

    q = [0.8, 0.8]
    for _ in range(50):
        r = residual(q)
        h = 1e-7
        j = []
        for k in range(2):
            qq = list(q)
            qq[k] += h
            rk = residual(qq)
            j.append(((rk[0] - r[0]) / h, (rk[1] - r[1]) / h))
        # 2x2 solve J dq = -r, columns of J are j[0], j[1]
        det = j[0][0] * j[1][1] - j[1][0] * j[0][1]
        dq0 = (-r[0] * j[1][1] + r[1] * j[1][0]) / det
        dq1 = (-r[1] * j[0][0] + r[0] * j[0][1]) / det
        q = [q[0] + dq0, q[1] + dq1]
        if abs(dq0) + abs(dq1) < 1e-13:
            break
    r = residual(q)
    q_max = g["thigh_max_rad"] - g["thigh_stop_rad"]
    if abs(r[0]) > 1e-9 or abs(r[1]) > 1e-9 or not all(0.0 <= qi <= q_max for qi in q):
        raise ParamError(
            p.get("_path", "params.toml"),
            "[keyframe] standing_l0_m",
            target,
            f"no balanced standing pose within the hip range 0..{q_max:.4f} rad (solved hips {q[0]:.4f}, {q[1]:.4f} rad; "
            "check [body] centre_m and the leg masses)",
        )
    return q[0], q[1]


def lying_pitch(p: dict, pose: LegPose) -> float:
    """Body pitch (rotation about +y, rad; negative = nose up) resting on the rear bumper.

    Wheel sphere and rear bumper both touch z = 0; bisection on the contact condition.
    """
    g, b = p["geometry"], p["body"]
    xc, _, zc = to_body(g, pose.c, 0.0)
    xb, zb = -b["bumper_x_m"], b["bumper_z_m"]

    def f(th):  # height of bumper bottom minus height of wheel bottom
        s, c = math.sin(th), math.cos(th)
        return (-xb * s + zb * c - b["bumper_radius_m"]) - (-xc * s + zc * c - g["wheel_radius_m"])

    lo, hi = -math.pi / 2.0, 0.0
    for _ in range(200):
        mid = (lo + hi) / 2.0
        if (f(mid) > 0.0) == (f(hi) > 0.0):
            hi = mid
        else:
            lo = mid
    return (lo + hi) / 2.0


def fmt(*xs: float, nd: int = 6) -> str:
    out = []
    for x in xs:
        s = f"{x:.{nd}f}".rstrip("0").rstrip(".")
        out.append("0" if s in ("-0", "") else s)
    return " ".join(out)


def key_qpos(p: dict, base_pos, base_quat, q_hip_a: float, q_hip_e: float) -> list[float]:
    g = p["geometry"]
    q_b, q_d = leg_qpos(g, q_hip_a, q_hip_e)
    leg = [q_hip_a, q_b, 0.0, q_hip_e, q_d]  # tree order: hip_a, knee_b, wheel, hip_e, knee_d
    return list(base_pos) + list(base_quat) + leg + leg


def keyframes(p: dict) -> dict[str, list[float]]:
    g = p["geometry"]
    r = g["wheel_radius_m"]
    qa, qe = standing_hips(p)
    st = five_bar(g, *hip_angles(g, qa, qe))
    # wheel below the base origin: base x put so the axle is at world x = 0
    standing = key_qpos(p, (-(st.c[0] - g["l5_m"] / 2.0), 0.0, r + st.c[1]), (1, 0, 0, 0), qa, qe)

    ly = five_bar(g, *hip_angles(g, 0.0, 0.0))
    th = lying_pitch(p, ly)
    xc, _, zc = to_body(g, ly.c, 0.0)
    s, c = math.sin(th), math.cos(th)
    z0 = r - (-xc * s + zc * c)
    x0 = -(xc * c + zc * s)  # axle at world x = 0
    lying = key_qpos(p, (x0, 0.0, z0), (math.cos(th / 2), 0.0, math.sin(th / 2), 0.0), 0.0, 0.0)
    return {"standing": standing, "lying": lying}


# ---------------------------------------------------------------------------
# XML writers


def header(what: str) -> str:
    return f"<!-- @generated by `{COMMAND}` from models/params.toml; do not edit. -->\n<!-- {what} -->\n"


def robot_xml(p: dict) -> str:
    g, b, leg, w = p["geometry"], p["body"], p["leg"], p["wheel"]
    mh, mw, ct, sim = p["motor"]["hip"], p["motor"]["wheel"], p["contact"], p["sim"]
    ref = five_bar(g, *hip_angles(g, 0.0, 0.0))
    sx, sy, sz = b["size_m"]
    m = b["mass_kg"]
    body_inertia = (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)
    rw, ww, mwh = g["wheel_radius_m"], g["wheel_width_m"], w["mass_kg"]
    # solid cylinder about its own axis (y) and across it
    wheel_inertia = (mwh * (3 * rw**2 + ww**2) / 12, mwh * rw**2 / 2, mwh * (3 * rw**2 + ww**2) / 12)
    q_max = g["thigh_max_rad"] - g["thigh_stop_rad"]
    out = [header("wheelleg: two-wheeled wheel-legged robot with five-bar legs (seed geometry).")]
    out.append(
        f"""<mujoco model="wheelleg">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{fmt(sim["timestep_s"])}" integrator="{sim["integrator"]}"/>

  <!-- robot constants with no MuJoCo element of their own, for lqr_design's generated ROBOT:
       the hip encoder zero (thigh angle below AE at the stop), the standing leg length and
       the wheel motor's no-load speed (the command governor's speed bound) -->
  <custom>
    <numeric name="thigh_stop_rad" data="{fmt(g["thigh_stop_rad"], nd=9)}"/>
    <numeric name="standing_l0_m" data="{fmt(p["keyframe"]["standing_l0_m"], nd=9)}"/>
    <numeric name="wheel_no_load_speed_rad_s" data="{fmt(p["motor"]["wheel"]["no_load_speed_rad_s"], nd=9)}"/>
  </custom>

  <default>
    <default class="wheelleg">
      <!-- robot geoms: contype 2 / conaffinity 1 collide with the world (1/1)
           but never with each other, so leg links pass through each other. -->
      <geom contype="2" conaffinity="1" friction="{fmt(*ct["friction"])}"/>
      <default class="link">
        <geom type="capsule" size="{fmt(leg["link_radius_m"])}" rgba="0.75 0.75 0.78 1"/>
      </default>
      <default class="knee">
        <joint type="hinge" axis="0 1 0"/>
      </default>
      <default class="hip">
        <joint type="hinge" range="0 {fmt(q_max)}" armature="{fmt(mh["armature_kgm2"])}" damping="{fmt(mh["damping_nm_s"])}" solreflimit="{fmt(*mh["limit_solref"])}"/>
        <motor ctrlrange="{fmt(-mh["peak_torque_nm"], mh["peak_torque_nm"])}"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" armature="{fmt(mw["armature_kgm2"])}" damping="{fmt(mw["damping_nm_s"])}"/>
        <motor ctrlrange="{fmt(-mw["peak_torque_nm"], mw["peak_torque_nm"])}"/>
      </default>
      <default class="axle">
        <site type="sphere" size="0.004" rgba="1 0.2 0.2 1" group="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 {fmt(rw + ref.c[1])}" childclass="wheelleg">
      <freejoint name="root"/>
      <!-- body {fmt(m)} kg: uniform box (hip motors, battery and boards inside) -->
      <inertial pos="{fmt(*b["centre_m"])}" mass="{fmt(m)}" diaginertia="{fmt(*body_inertia, nd=8)}"/>
      <geom name="body" type="box" pos="{fmt(*b["centre_m"])}" size="{fmt(sx / 2, sy / 2, sz / 2)}" mass="0" rgba="0.2 0.3 0.5 1"/>
      <!-- bumpers: what the body rests on when lying down -->
      <geom name="bumper_rear" type="capsule" fromto="{fmt(-b["bumper_x_m"], -b["bumper_half_length_m"], b["bumper_z_m"], -b["bumper_x_m"], b["bumper_half_length_m"], b["bumper_z_m"])}" size="{fmt(b["bumper_radius_m"])}" mass="0" rgba="0.1 0.1 0.1 1"/>
      <geom name="bumper_front" type="capsule" fromto="{fmt(b["bumper_x_m"], -b["bumper_half_length_m"], b["bumper_z_m"], b["bumper_x_m"], b["bumper_half_length_m"], b["bumper_z_m"])}" size="{fmt(b["bumper_radius_m"])}" mass="0" rgba="0.1 0.1 0.1 1"/>
      <site name="imu" pos="{fmt(*b["imu_pos_m"])}" size="0.01" rgba="0 1 0 1"/>
"""
    )
    for side, s in SIDES:
        y = s * g["leg_plane_y_m"]
        a_pt = to_body(g, (0.0, 0.0), y)
        e_pt = to_body(g, (g["l5_m"], 0.0), y)
        b_pt = to_body(g, ref.b, y)
        d_pt = to_body(g, ref.d, y)
        c_pt = to_body(g, ref.c, y)
        wheel_dy = s * (g["half_track_m"] - g["leg_plane_y_m"])
        hm = leg["wheel_motor_length_m"]
        out.append(
            f"""
      <!-- {side} leg: rear chain A-B-C carries the wheel, front chain E-D closes at C -->
      <site name="{side}_a" pos="{fmt(*a_pt)}" class="axle"/>
      <site name="{side}_e" pos="{fmt(*e_pt)}" class="axle"/>
      <body name="{side}_thigh_a" pos="{fmt(*a_pt)}">
        <!-- axis -y: qpos grows as the rear thigh swings down; 0 at the mechanical stop -->
        <joint name="{side}_hip_a" class="hip" axis="0 -1 0"/>
        <geom name="{side}_thigh_a" class="link" fromto="0 0 0 {fmt(*sub(b_pt, a_pt))}" mass="{fmt(leg["thigh_mass_kg"])}"/>
        <body name="{side}_shank_b" pos="{fmt(*sub(b_pt, a_pt))}">
          <joint name="{side}_knee_b" class="knee"/>
          <geom name="{side}_shank_b" class="link" fromto="0 0 0 {fmt(*sub(c_pt, b_pt))}" mass="{fmt(leg["shank_mass_kg"])}"/>
          <!-- wheel motor (M3508 P19) housing on the axle -->
          <geom name="{side}_wheel_motor" type="cylinder" pos="{fmt(*sub(c_pt, b_pt))}" zaxis="0 1 0" size="{fmt(leg["wheel_motor_radius_m"], hm / 2)}" mass="{fmt(leg["wheel_motor_mass_kg"])}" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
          <site name="{side}_c_b" pos="{fmt(*sub(c_pt, b_pt))}" class="axle"/>
          <body name="{side}_wheel" pos="{fmt(c_pt[0] - b_pt[0], wheel_dy, c_pt[2] - b_pt[2])}">
            <joint name="{side}_wheel" class="wheel"/>
            <inertial pos="0 0 0" mass="{fmt(mwh)}" diaginertia="{fmt(*wheel_inertia, nd=9)}"/>
            <!-- collision: sphere (rounded tyre, one contact point), visual: cylinder -->
            <geom name="{side}_wheel" type="sphere" size="{fmt(rw)}" mass="0" rgba="0 0 0 0"/>
            <geom name="{side}_wheel_visual" type="cylinder" zaxis="0 1 0" size="{fmt(rw, ww / 2)}" mass="0" contype="0" conaffinity="0" rgba="0.15 0.15 0.15 1"/>
          </body>
        </body>
      </body>
      <body name="{side}_thigh_e" pos="{fmt(*e_pt)}">
        <!-- axis +y: qpos grows as the front thigh swings down -->
        <joint name="{side}_hip_e" class="hip" axis="0 1 0"/>
        <geom name="{side}_thigh_e" class="link" fromto="0 0 0 {fmt(*sub(d_pt, e_pt))}" mass="{fmt(leg["thigh_mass_kg"])}"/>
        <body name="{side}_shank_d" pos="{fmt(*sub(d_pt, e_pt))}">
          <joint name="{side}_knee_d" class="knee"/>
          <geom name="{side}_shank_d" class="link" fromto="0 0 0 {fmt(*sub(c_pt, d_pt))}" mass="{fmt(leg["shank_mass_kg"])}"/>
          <site name="{side}_c_d" pos="{fmt(*sub(c_pt, d_pt))}" class="axle"/>
        </body>
      </body>
"""
        )
    out.append("    </body>\n  </worldbody>\n")
    sr, si = sim["loop_solref"], sim["loop_solimp"]
    out.append(
        f"""
  <!-- five-bar loop closure: the front shank's end is pinned to the axle C of the rear shank -->
  <equality>
    <connect name="left_loop" site1="left_c_d" site2="left_c_b" solref="{fmt(*sr)}" solimp="{fmt(*si)}"/>
    <connect name="right_loop" site1="right_c_d" site2="right_c_b" solref="{fmt(*sr)}" solimp="{fmt(*si)}"/>
  </equality>

  <!-- torque motors, N m at the joint; torque-speed envelope in wheelleg.motors -->
  <actuator>
"""
    )
    for side, _ in SIDES:
        for j, cls in (("hip_a", "hip"), ("hip_e", "hip"), ("wheel", "wheel")):
            out.append(f'    <motor name="{side}_{j}" joint="{side}_{j}" class="{cls}"/>\n')
    out.append("  </actuator>\n\n  <sensor>\n")
    out.append('    <framequat name="imu_quat" objtype="site" objname="imu"/>\n')
    out.append('    <gyro name="imu_gyro" site="imu"/>\n')
    out.append('    <accelerometer name="imu_acc" site="imu"/>\n')
    for side, _ in SIDES:
        for j in ("hip_a", "hip_e", "wheel"):
            out.append(f'    <jointpos name="{side}_{j}_pos" joint="{side}_{j}"/>\n')
            out.append(f'    <jointvel name="{side}_{j}_vel" joint="{side}_{j}"/>\n')
    out.append("  </sensor>\n\n  <keyframe>\n")
    for name, q in keyframes(p).items():
        out.append(f'    <key name="{name}" qpos="{fmt(*q, nd=9)}"/>\n')
    out.append("  </keyframe>\n</mujoco>\n")
    return "".join(out)


def scene_xml(p: dict, what: str, terrain: str, floor_z: float = 0.0, extra: str = "") -> str:
    fr = fmt(*p["contact"]["floor_friction"])
    return (
        header(what)
        + f"""<mujoco model="wheelleg {what.split(":")[0]}">
  <include file="wheelleg.xml"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="5 5" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 {fmt(floor_z)}" material="grid" friction="{fr}"/>
{terrain}  </worldbody>
{extra}</mujoco>
"""
    )


def scenes(p: dict) -> dict[str, str]:
    t = p["terrain"]
    fr = fmt(*p["contact"]["floor_friction"])
    out = {"scene.xml": scene_xml(p, "scene: the robot on a flat floor", "")}

    h, x = t["step_height_m"], t["step_x_m"]
    out["scene_step.xml"] = scene_xml(
        p,
        f"scene_step: a {fmt(h)} m step up whose edge is at x = {fmt(x)} m",
        f'    <geom name="step" type="box" pos="{fmt(x + 2.0, 0, h / 2)}" size="2 1.5 {fmt(h / 2)}" rgba="0.6 0.5 0.4 1" friction="{fr}"/>\n',
    )
    for hp in t["platform_heights_m"]:
        xe = t["platform_edge_x_m"]
        cm = int(round(hp * 100))
        # the platform top is z = 0 so the robot's keyframes apply; the floor lies h below
        out[f"scene_platform_{cm:03d}.xml"] = scene_xml(
            p,
            f"scene_platform_{cm:03d}: start on a platform {fmt(hp)} m high, edge at x = {fmt(xe)} m; floor at z = -{fmt(hp)} m",
            f'    <geom name="platform" type="box" pos="{fmt(xe - 1.5, 0, -hp / 2)}" size="1.5 1.5 {fmt(hp / 2)}" rgba="0.6 0.5 0.4 1" friction="{fr}"/>\n',
            floor_z=-hp,
        )

    beta = math.radians(t["slope_deg"])
    # the slope is the floor itself, rolled about x (left side up); a scene key puts the
    # standing robot on it (the standing key rotated rigidly about the x axis).
    st = keyframes(p)["standing"]
    pos = st[0:3]
    rot = (pos[0], pos[1] * math.cos(beta) - pos[2] * math.sin(beta), pos[1] * math.sin(beta) + pos[2] * math.cos(beta))
    quat = (math.cos(beta / 2), math.sin(beta / 2), 0.0, 0.0)
    slope_key = list(rot) + list(quat) + st[7:]
    out["scene_slope.xml"] = scene_xml(
        p,
        f"scene_slope: the floor is a {fmt(t['slope_deg'])} deg lateral slope (rolled about x, left side up); start from key standing_slope",
        "",
        extra=f'\n  <keyframe>\n    <key name="standing_slope" qpos="{fmt(*slope_key, nd=9)}"/>\n  </keyframe>\n',
    ).replace(
        'pos="0 0 0" material="grid"',
        f'pos="0 0 0" quat="{fmt(*quat, nd=9)}" material="grid"',
    )

    rng = random.Random(t["bumps_seed"])
    lo, hi = t["bumps_height_range_m"]
    x0, x1 = t["bumps_x_range_m"]
    rad = 0.04  # bump = cap of a sphere of radius 4 cm, height h above the floor
    bumps = []
    for i in range(t["bumps_count"]):
        hb = lo + (hi - lo) * rng.random()
        bx = x0 + (x1 - x0) * rng.random()
        by = -0.4 + 0.8 * rng.random()
        bumps.append(
            f'    <geom name="bump_{i:02d}" type="sphere" size="{rad}" pos="{fmt(bx, by, hb - rad, nd=4)}" rgba="0.6 0.5 0.4 1" friction="{fr}"/>\n'
        )
    out["scene_bumps.xml"] = scene_xml(
        p,
        f"scene_bumps: {t['bumps_count']} bumps {fmt(lo * 100)}-{fmt(hi * 100)} cm high (sphere caps) for x in [{fmt(x0)}, {fmt(x1)}] m, |y| < 0.4 m",
        "".join(bumps),
    )
    wx, wh = t["wall_x_m"], t["wall_height_m"]
    out["scene_wall.xml"] = scene_xml(
        p,
        f"scene_wall: a rigid wall {fmt(wh)} m high whose face is at x = {fmt(wx)} m",
        f'    <geom name="wall" type="box" pos="{fmt(wx + 0.05, 0, wh / 2)}" size="0.05 1.5 {fmt(wh / 2)}" rgba="0.7 0.7 0.7 1" friction="{fr}"/>\n',
    )
    return out


def generate(out_dir: Path = HERE, params_path: Path = HERE / "params.toml") -> list[Path]:
    p = dict(load_params(params_path), _path=params_path)  # _path: for the keyframe's error message
    files = {"wheelleg.xml": robot_xml(p), **scenes(p)}
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in files.items():
        path = out_dir / name
        path.write_text(text)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python models/generate.py", description="Write the MJCF robot and scenes from a params.toml.")
    ap.add_argument("out_dir", nargs="?", type=Path, default=HERE, help="where to write (default: the models folder)")
    ap.add_argument("--params", type=Path, default=HERE / "params.toml", help="parameter file (default: models/params.toml)")
    args = ap.parse_args(argv)
    try:
        for path in generate(args.out_dir, args.params):
            print(path)
    except ParamError as e:
        print(f"generate.py: error: {e}", file=sys.stderr)
        return 2  # the project's code for bad input
    return 0


if __name__ == "__main__":
    sys.exit(main())
