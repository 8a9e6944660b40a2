"""Aided attitude (issue 17): the body acceleration the controller knows from odometry
(forward, centripetal v·ψ̇) goes to the on-board AHRS; without it a sustained turn drags
the estimate off.

Measured on s30a_drive_circles (30 s at 1.5 m/s, 1.5 rad/s), seeds 0-3: aided 0.39, 0.39,
0.73, 0.23°; unaided 7.83, 7.89, 7.93, 8.00° (the criterion is the issue's 1°).
"""

from __future__ import annotations

import pytest

import wheelleg
from wheelleg.sim import run_scenario


def _attitude(result) -> float:
    (c,) = [c for c in result.criteria if c.check.metric == "max_attitude_err_deg"]
    return c.value


@pytest.mark.parametrize("name", ["s30a_drive_circles"])
def test_the_circles_need_the_aid(name: str) -> None:
    aided = run_scenario(name, seed=0)
    unaided = run_scenario(name, seed=0, controller=wheelleg.Controller(attitude_aid=False))
    print(f"{name} seed 0: attitude error aided {_attitude(aided):.2f}°, unaided {_attitude(unaided):.2f}°")
    assert aided.passed
    assert _attitude(aided) < 1.0
    assert _attitude(unaided) > 5.0
    assert not unaided.passed
