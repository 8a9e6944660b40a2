"""LQR gain-schedule design for the wheelleg robot.

`python -m lqr_design` reads the robot from models/wheelleg.xml, linearizes the
seed's one-leg + half-body model (eqs. 1.1-1.9, DESIGN.md §3 errata fixed) at
evenly spaced leg lengths, solves LQR at each, fits every gain with a cubic in
L0 (metres) and writes rust/core/src/gains.rs.
"""

from .errors import DesignError
from .pipeline import Design, run_design

__all__ = ["Design", "DesignError", "run_design"]
