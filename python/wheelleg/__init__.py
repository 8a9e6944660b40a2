"""wheelleg: a software-in-the-loop testbench for five-bar wheel-legged robots.

The controller is the Rust crate ``wheelleg-core``, compiled into
``wheelleg._native``; this package re-exports its public types and adds the
MuJoCo harness around it. All quantities are SI (m, rad, s, kg, N, N·m).
"""

from wheelleg._native import FiveBar, LegPose, __version__

__all__ = [
    "FiveBar",
    "LegPose",
    "__version__",
]
