"""Platform drops beyond the scenario files (wheelleg.sim.drop_sweep): every height at roll-off
speeds 0.3-1.0 m/s, six IMU-noise seeds each, judged by the s12 criteria.

The committed table results/drop_sweep.md (`wheelleg sweep --markdown results/drop_sweep.md`)
is the claim: every cell it shows as landing (at least 5 of 6 seeds) must still land at 5 of 6
or more. The gaps (0.3-0.4 m/s; 0.65-0.7 m/s off the higher platforms) are recorded, not
held. This run's table goes to results/local/drop_sweep.md (ignored by git).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from wheelleg.sim import drop_sweep

#: a cell that lands at this many seeds or more is a claim the sweep holds
LANDS = 5


@pytest.mark.slow
def test_drop_sweep(request):
    root = Path(request.config.rootpath)
    claimed = drop_sweep.parse_markdown((root / "results" / "drop_sweep.md").read_text())
    landed = drop_sweep.sweep()
    out = root / "results" / "local" / "drop_sweep.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(drop_sweep.markdown(landed, len(drop_sweep.SEEDS), "pytest tests/sim/test_drop_robustness.py"))
    assert set(claimed) == set(landed), "results/drop_sweep.md has other cells than the sweep: rewrite it"
    short = {cell: n for cell, n in landed.items() if claimed[cell] >= LANDS and n < LANDS}
    assert not short, f"claimed landing cells (>= {LANDS}/6 in results/drop_sweep.md) now below it: {short}"
