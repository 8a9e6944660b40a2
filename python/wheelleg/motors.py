"""Torque–speed envelopes of the robot's motors.

MuJoCo `motor` actuators deliver any torque at any speed; real motors cannot.
The harness passes every commanded torque through `MotorSpec.limit` before
writing it to `data.ctrl`.

Model: a voltage-limited DC motor. While motoring (torque and speed of the same
sign) the available torque falls linearly with speed along the line through the
manual's rated point (rated torque at rated speed) and the no-load point (zero
torque at no-load speed), and is capped by the peak torque. While braking
(torque opposing the motion) the full peak torque is available.
Sources of the figures: models/README.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MotorSpec:
    """One motor type, figures at the output shaft (after any gearbox)."""

    name: str
    peak_torque_nm: float
    rated_torque_nm: float
    rated_speed_rad_s: float
    no_load_speed_rad_s: float

    @property
    def speed_droop_nm_per_rad_s(self) -> float:
        """Slope of the voltage-limit line, N·m per rad/s."""
        return self.rated_torque_nm / (self.no_load_speed_rad_s - self.rated_speed_rad_s)

    @property
    def corner_speed_rad_s(self) -> float:
        """Speed above which the peak torque is no longer available while motoring, rad/s."""
        return self.no_load_speed_rad_s - self.peak_torque_nm / self.speed_droop_nm_per_rad_s

    def max_motoring_torque_nm(self, speed_rad_s):
        """Largest torque magnitude the motor can deliver in the direction of motion at |speed|, N·m."""
        w = np.abs(np.asarray(speed_rad_s, dtype=float))
        line = self.speed_droop_nm_per_rad_s * (self.no_load_speed_rad_s - w)
        return np.clip(line, 0.0, self.peak_torque_nm)

    def limit(self, torque_cmd_nm, speed_rad_s):
        """Torque the motor delivers for a command at a joint speed, N·m (scalars or arrays).

        Braking (command opposing speed) and standstill: clipped to ±peak.
        Motoring: clipped to ±max_motoring_torque_nm(speed).
        """
        tau = np.asarray(torque_cmd_nm, dtype=float)
        w = np.asarray(speed_rad_s, dtype=float)
        motoring = tau * w > 0.0
        cap = np.where(motoring, self.max_motoring_torque_nm(w), self.peak_torque_nm)
        out = np.clip(tau, -cap, cap)
        return float(out) if out.ndim == 0 else out


# Xiaomi CyberGear micro motor (hip joints A and E): user manual §1.3.
CYBERGEAR_PEAK_TORQUE_NM = 12.0
CYBERGEAR_RATED_TORQUE_NM = 4.0
CYBERGEAR_RATED_SPEED_RAD_S = 240.0 * 2.0 * np.pi / 60.0  # 240 rpm at 4 N·m
CYBERGEAR_NO_LOAD_SPEED_RAD_S = 296.0 * 2.0 * np.pi / 60.0  # 296 rpm
CYBERGEAR = MotorSpec(
    "CyberGear",
    CYBERGEAR_PEAK_TORQUE_NM,
    CYBERGEAR_RATED_TORQUE_NM,
    CYBERGEAR_RATED_SPEED_RAD_S,
    CYBERGEAR_NO_LOAD_SPEED_RAD_S,
)

# DJI M3508 P19 (3591/187 gearbox) on a C620 ESC (wheels): peak set by the C620's 20 A
# at 0.3 N·m/A; rated 3 N·m at 469 rpm; 482 rpm no load.
M3508_TORQUE_CONSTANT_NM_PER_A = 0.3
C620_MAX_CURRENT_A = 20.0
M3508_PEAK_TORQUE_NM = M3508_TORQUE_CONSTANT_NM_PER_A * C620_MAX_CURRENT_A
M3508_RATED_TORQUE_NM = 3.0
M3508_RATED_SPEED_RAD_S = 469.0 * 2.0 * np.pi / 60.0
M3508_NO_LOAD_SPEED_RAD_S = 482.0 * 2.0 * np.pi / 60.0
M3508 = MotorSpec(
    "M3508 P19 + C620",
    M3508_PEAK_TORQUE_NM,
    M3508_RATED_TORQUE_NM,
    M3508_RATED_SPEED_RAD_S,
    M3508_NO_LOAD_SPEED_RAD_S,
)

#: Motor type of every actuator in models/wheelleg.xml.
ACTUATOR_MOTORS = {
    "left_hip_a": CYBERGEAR,
    "left_hip_e": CYBERGEAR,
    "left_wheel": M3508,
    "right_hip_a": CYBERGEAR,
    "right_hip_e": CYBERGEAR,
    "right_wheel": M3508,
}
