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

from wheelleg.model import params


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

    @classmethod
    def from_params(cls, name: str, table: dict) -> MotorSpec:
        """A motor from its models/params.toml table ([motor.hip], [motor.wheel])."""
        return cls(name, table["peak_torque_nm"], table["rated_torque_nm"], table["rated_speed_rad_s"], table["no_load_speed_rad_s"])


# The figures live in models/params.toml ([motor.hip]: Xiaomi CyberGear, user manual §1.3;
# [motor.wheel]: DJI M3508 P19 on a C620 ESC); sources in models/README.md.
CYBERGEAR = MotorSpec.from_params("CyberGear", params()["motor"]["hip"])
M3508 = MotorSpec.from_params("M3508 P19 + C620", params()["motor"]["wheel"])
M3508_PEAK_TORQUE_NM = M3508.peak_torque_nm
M3508_NO_LOAD_SPEED_RAD_S = M3508.no_load_speed_rad_s
# The C620's current codec on the wheel bus (not the envelope): 20 A full scale at 0.3 N·m/A.
M3508_TORQUE_CONSTANT_NM_PER_A = 0.3
C620_MAX_CURRENT_A = 20.0


def actuator_motors(p: dict) -> dict[str, MotorSpec]:
    """Motor type of every actuator of the robot whose params.toml is `p` (hips: [motor.hip], wheels: [motor.wheel])."""
    hip, wheel = MotorSpec.from_params(CYBERGEAR.name, p["motor"]["hip"]), MotorSpec.from_params(M3508.name, p["motor"]["wheel"])
    return {f"{s}_{j}": (wheel if j == "wheel" else hip) for s in ("left", "right") for j in ("hip_a", "hip_e", "wheel")}


#: Motor type of every actuator in models/wheelleg.xml.
ACTUATOR_MOTORS = actuator_motors(params())
