"""`--check`: is the committed gains.rs what a fresh run writes?"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

import numpy as np

_NUM = re.compile(r"-?\d+\.\d*(?:[eE][-+]?\d+)?")
_DIGEST = re.compile(r"inputs sha256: ([0-9a-f]{64})")
# f32 literals may differ by a few ulps between LAPACK builds; more than this is drift.
_REL_TOL = 1e-5


@dataclass(frozen=True)
class CheckResult:
    ok: bool
    summary: str


def compare(committed: str | None, fresh: str) -> CheckResult:
    if committed is None:
        return CheckResult(False, "gains.rs does not exist; run `python -m lqr_design` to write it")
    if committed == fresh:
        return CheckResult(True, "gains.rs is up to date (identical to a fresh run)")
    lines = []
    old_d, new_d = _DIGEST.search(committed), _DIGEST.search(fresh)
    if not old_d or old_d.group(1) != (new_d.group(1) if new_d else None):
        lines.append(
            f"inputs changed: committed sha256 {old_d.group(1)[:16] if old_d else 'missing'}…, "
            f"model+config now hash to {new_d.group(1)[:16] if new_d else '?'}…"
        )
    old_skel, new_skel = _NUM.sub("#", committed), _NUM.sub("#", fresh)
    old_n = np.array([float(v) for v in _NUM.findall(committed)])
    new_n = np.array([float(v) for v in _NUM.findall(fresh)])
    if old_skel == new_skel and old_n.shape == new_n.shape:
        diff = np.abs(old_n - new_n)
        bad = diff > _REL_TOL * np.maximum(np.abs(old_n), np.abs(new_n)) + 1e-12
        if not lines and not bad.any():
            return CheckResult(True, f"gains.rs is up to date ({int((diff > 0).sum())} literals differ by float noise only)")
        if bad.any():
            worst = int(np.argmax(diff / (np.abs(new_n) + 1e-12)))
            lines.append(f"{int(bad.sum())} of {len(new_n)} numbers differ; e.g. committed {old_n[worst]!r}, fresh {new_n[worst]!r}")
    else:
        lines.append("the text differs beyond numbers (layout, fields or header)")
    udiff = list(difflib.unified_diff(committed.splitlines(), fresh.splitlines(), "committed", "fresh", lineterm="", n=0))
    shown = udiff[:40] + ([f"... {len(udiff) - 40} more diff lines"] if len(udiff) > 40 else [])
    lines += shown
    lines.append("gains.rs is stale: run `python -m lqr_design` and commit the result")
    return CheckResult(False, "\n".join(lines))
