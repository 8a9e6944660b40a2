"""Type stubs and documentation of ``wheelleg._native`` (the Rust core).

All quantities are SI. Angles follow ``docs/conventions.md``: leg frame with the
rear hip A at the origin, front hip E at (l5, 0), x forward, y down (toward the
wheel). Errors are raised as ``ValueError`` with a message naming the bad value.
"""

from typing import TypedDict, final

import numpy as np
import numpy.typing as npt

__all__ = ["FiveBar", "LegPose", "__version__"]

__version__: str

@final
class LegPose:
    """One pose of a five-bar leg, from :meth:`FiveBar.forward`."""

    @property
    def l0(self) -> float:
        """Virtual leg length from the midpoint of AE to the wheel axle C (m)."""
    @property
    def phi0(self) -> float:
        """Virtual leg angle (rad); pi/2 when the leg is perpendicular to AE."""
    @property
    def phi1(self) -> float:
        """Rear hip angle (rad), as given."""
    @property
    def phi4(self) -> float:
        """Front hip angle (rad), as given."""
    @property
    def phi2(self) -> float:
        """Rear shank angle, of B->C (rad)."""
    @property
    def phi3(self) -> float:
        """Front shank angle, of D->C (rad)."""
    @property
    def b(self) -> tuple[float, float]:
        """Rear knee B (x, y) in the leg frame (m)."""
    @property
    def d(self) -> tuple[float, float]:
        """Front knee D (x, y) in the leg frame (m)."""
    @property
    def c(self) -> tuple[float, float]:
        """Wheel axle C (x, y) in the leg frame (m)."""

class _ForwardMany(TypedDict):
    l0: npt.NDArray[np.float64]
    phi0: npt.NDArray[np.float64]
    phi2: npt.NDArray[np.float64]
    phi3: npt.NDArray[np.float64]
    cx: npt.NDArray[np.float64]
    cy: npt.NDArray[np.float64]
    ok: npt.NDArray[np.bool_]

@final
class FiveBar:
    """Link lengths of a five-bar leg (m); the defaults are the seed robot's.

    Raises ``ValueError`` when a length is not finite or outside [1 mm, 10 m].
    """

    def __new__(
        cls, l1: float = 0.11, l2: float = 0.18, l3: float = 0.18, l4: float = 0.11, l5: float = 0.09
    ) -> FiveBar: ...
    @property
    def l1(self) -> float:
        """Rear thigh A-B (m)."""
    @property
    def l2(self) -> float:
        """Rear shank B-C (m)."""
    @property
    def l3(self) -> float:
        """Front shank D-C (m)."""
    @property
    def l4(self) -> float:
        """Front thigh E-D (m)."""
    @property
    def l5(self) -> float:
        """Hip spacing A-E (m)."""
    def __eq__(self, other: object, /) -> bool: ...
    def forward(self, phi1: float, phi4: float) -> LegPose:
        """Forward kinematics from the hip angles (rad).

        Raises ``ValueError`` for non-finite angles, unreachable poses (the knee
        circles do not meet) and singular ones (L0 ~ 0).
        """
    def inverse(self, l0: float, phi0: float) -> tuple[float, float]:
        """Hip angles (phi1, phi4) (rad) that put the axle at (l0 (m), phi0 (rad)).

        Working branch: knees outside the hips. phi1 in (-pi/2, 3pi/2], phi4 in
        (-pi, pi]. Raises ``ValueError`` when the point is out of reach.
        """
    def jacobian(self, phi1: float, phi4: float) -> npt.NDArray[np.float64]:
        """J = d(l0, phi0)/d(phi1, phi4), a 2x2 array (row 0 m/rad, row 1 rad/rad).

        Raises ``ValueError`` at singular poses (|sin(phi3 - phi2)| < 1e-3).
        """
    def joint_torques(self, phi1: float, phi4: float, force: float, torque: float) -> tuple[float, float]:
        """VMC: virtual force F (N, extends the leg) and torque Tp (N m, +phi0)
        to hip torques (T1, T4) = J^T (F, Tp) (N m)."""
    def virtual_forces(self, phi1: float, phi4: float, t1: float, t4: float) -> tuple[float, float]:
        """Inverse VMC: measured hip torques (T1, T4) (N m) to (F (N), Tp (N m)).

        Raises ``ValueError`` where det J ~ 0.
        """
    def leg_velocity(self, phi1: float, phi4: float, dphi1: float, dphi4: float) -> tuple[float, float]:
        """Joint rates (rad/s) to (dl0 (m/s), dphi0 (rad/s)) = J qdot."""
    def forward_many(self, phi1: npt.ArrayLike, phi4: npt.ArrayLike, strict: bool = True) -> _ForwardMany:
        """Vectorised :meth:`forward` over 1-D arrays; float64 results of the f32 core.

        ``strict=True`` raises ``ValueError`` naming the index of the first bad
        pose; ``strict=False`` returns NaN there and ``ok[i] = False``.
        """
    def inverse_many(
        self, l0: npt.ArrayLike, phi0: npt.ArrayLike, strict: bool = True
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Vectorised :meth:`inverse`; returns (phi1, phi4) arrays (rad)."""
    def jacobian_many(
        self, phi1: npt.ArrayLike, phi4: npt.ArrayLike, strict: bool = True
    ) -> npt.NDArray[np.float64]:
        """Vectorised :meth:`jacobian`: an (N, 2, 2) array."""
