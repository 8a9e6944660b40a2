"""wheelleg: a software-in-the-loop testbench for five-bar wheel-legged robots.

The controller is the Rust crate ``wheelleg-core``, compiled into
``wheelleg._native``; this package re-exports its public types and adds the
MuJoCo harness around it. All quantities are SI (m, rad, s, kg, N, N·m).
"""

from wheelleg._native import (
    GAIN_COEFFS,
    L0_MAX_M,
    L0_MIN_M,
    ROBOT,
    SENSOR_LAYOUT,
    TELEMETRY_NAMES,
    Command,
    Controller,
    FiveBar,
    LegPose,
    SensorFrame,
    __version__,
    lqr_gain,
)
from wheelleg import sim

__all__ = [
    "GAIN_COEFFS",
    "L0_MAX_M",
    "L0_MIN_M",
    "ROBOT",
    "SENSOR_LAYOUT",
    "TELEMETRY_NAMES",
    "Command",
    "Controller",
    "FiveBar",
    "LegPose",
    "SensorFrame",
    "__version__",
    "lqr_gain",
    "sim",
]
