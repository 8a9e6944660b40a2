"""wheelleg: a software-in-the-loop testbench for five-bar wheel-legged robots.

The controller is the Rust crate ``wheelleg-core``, compiled into
``wheelleg._native``; this package re-exports its public types and adds the
MuJoCo harness around it. All quantities are SI (m, rad, s, kg, N, N·m).
"""

from wheelleg import sim
from wheelleg._native import (
    GAIN_COEFFS,
    L0_MAX_M,
    L0_MIN_M,
    ROBOT,
    SENSOR_LAYOUT,
    TELEMETRY_NAMES,
    Ahrs,
    Command,
    Controller,
    FiveBar,
    LegPose,
    RemoteMapper,
    SensorFrame,
    WheelOdometer,
    __version__,
    decode_c620_currents,
    decode_c620_feedback,
    decode_cybergear_command,
    decode_cybergear_feedback,
    encode_c620_currents,
    encode_c620_feedback,
    encode_cybergear_feedback,
    encode_dbus,
    encode_motion,
    lqr_gain,
    parse_dbus,
)

__all__ = [
    "GAIN_COEFFS",
    "L0_MAX_M",
    "L0_MIN_M",
    "ROBOT",
    "SENSOR_LAYOUT",
    "TELEMETRY_NAMES",
    "Ahrs",
    "Command",
    "Controller",
    "FiveBar",
    "LegPose",
    "RemoteMapper",
    "SensorFrame",
    "WheelOdometer",
    "__version__",
    "decode_c620_currents",
    "decode_c620_feedback",
    "decode_cybergear_command",
    "decode_cybergear_feedback",
    "encode_c620_currents",
    "encode_c620_feedback",
    "encode_cybergear_feedback",
    "encode_dbus",
    "encode_motion",
    "lqr_gain",
    "parse_dbus",
    "sim",
]
