"""The statistics of a campaign report: success rates with Wilson intervals, and which parameters
separate failures from passes (a rank-based AUC, the Mann–Whitney U statistic)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (no continuity correction); (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class Separation:
    """How well one parameter separates failures from passes."""

    parameter: str
    auc: float  # P(value of a failing run > value of a passing run) + ½ P(tie): 0.5 = no separation
    p_value: float  # Mann–Whitney U, two-sided
    n_fail: int
    n_pass: int

    @property
    def strength(self) -> float:
        """|AUC − ½|·2: 0 no separation, 1 a threshold on this parameter alone sorts every run."""
        return abs(self.auc - 0.5) * 2.0

    @property
    def direction(self) -> str:
        return "high" if self.auc > 0.5 else "low"


def separation(parameter: str, values: np.ndarray, failed: np.ndarray) -> Separation | None:
    """AUC of `values` for telling failed from passed runs; None when either group is empty or the
    parameter does not vary."""
    from scipy.stats import mannwhitneyu

    v = np.asarray(values, dtype=float)
    f = np.asarray(failed, dtype=bool)
    ok = np.isfinite(v)
    v, f = v[ok], f[ok]
    fail, good = v[f], v[~f]
    if len(fail) == 0 or len(good) == 0 or np.ptp(v) == 0.0:
        return None
    res = mannwhitneyu(fail, good, alternative="two-sided")
    return Separation(parameter, float(res.statistic) / (len(fail) * len(good)), float(res.pvalue), len(fail), len(good))


def stratified_separation(
    parameter: str, values: np.ndarray, failed: np.ndarray, strata: np.ndarray, permutations: int = 2000
) -> Separation | None:
    """AUC of `values` comparing failures with passes of the same stratum (scenario) only — so a parameter
    is not credited with the difference between scenarios' base rates — pooled over strata as
    ΣU_s / Σ n_fail,s·n_pass,s; p-value two-sided by permuting the verdicts within each stratum
    (seeded: the report is reproducible). None when no stratum has both verdicts."""
    from scipy.stats import rankdata

    v = np.asarray(values, dtype=float)
    f = np.asarray(failed, dtype=bool)
    s = np.asarray(strata)
    ok = np.isfinite(v)
    v, f, s = v[ok], f[ok], s[ok]
    rng = np.random.default_rng(0)
    observed, pairs, n_fail, n_pass = 0.0, 0, 0, 0
    null = np.zeros(permutations)
    for stratum in np.unique(s):
        m = s == stratum
        fs = f[m]
        k, n = int(fs.sum()), int(m.sum())
        if k == 0 or k == n or np.ptp(v[m]) == 0.0:
            continue
        ranks = rankdata(v[m])
        offset = k * (k + 1) / 2
        observed += ranks[fs].sum() - offset
        pairs += k * (n - k)
        n_fail, n_pass = n_fail + k, n_pass + n - k
        # permuted verdicts: k failures drawn at random among the stratum's n runs
        perm = rng.permuted(np.tile(fs, (permutations, 1)), axis=1)
        null += (perm * ranks).sum(axis=1) - offset
    if pairs == 0:
        return None
    auc = observed / pairs
    null_auc = null / pairs
    p = (1 + np.sum(np.abs(null_auc - 0.5) >= abs(auc - 0.5) - 1e-12)) / (permutations + 1)
    return Separation(parameter, float(auc), float(p), n_fail, n_pass)
