"""`wheelleg campaign report DIR`: DIR/report.md with PNG plots, from the runs written in DIR.

What it shows: the success rate overall, per scenario and per robot with 95 % Wilson intervals; which
criteria fail; which sampled parameters separate failures from passes (rank AUC, Mann–Whitney p-value
with a Bonferroni correction; the IMU seed is a negative control: it must not separate); per-parameter
plots of where the failures sit; the worst runs; and for every failing run the command that re-runs it.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.campaign.results import CAMPAIGN_FILE, ResultsDir
from wheelleg.campaign.runner import rerun_command
from wheelleg.campaign.stats import Separation, separation, stratified_separation, wilson_interval
from wheelleg.sim.scenario import RISE_MARGIN_METRIC

REPORT_FILE = "report.md"
#: Disturbance figures ranked with the sampled parameters.
DISTURBANCE_COLUMNS = ("push_count", "push_peak_force_n", "push_total_impulse_n_s")
WORST_RUNS = 15
BINS = 6
_PASS, _FAIL = "#2a9d3f", "#d62728"


def write_report(folder: Path) -> Path:
    """Write folder/report.md and its PNGs; returns the report's path."""
    results = ResultsDir(folder)
    rows = results.read().to_pylist()
    meta = results.meta()
    campaign_path = meta["campaign"]
    params = _parameters(rows)
    lines = _header(meta, rows, folder)
    lines += _rates(rows, folder)
    lines += _criteria(rows)
    lines += _separation(rows, params)
    lines += _parameter_plots(rows, params, folder)
    lines += _worst(rows, campaign_path)
    lines += _rerun_all(rows, campaign_path)
    path = folder / REPORT_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


# -- sections ---------------------------------------------------------------------------------------
def _header(meta: dict, rows: list[dict], folder: Path) -> list[str]:
    scenarios = sorted({r["scenario"] for r in rows})
    samples = sorted({r["sample"] for r in rows})
    wall = sum(r["wall_time_s"] or 0.0 for r in rows)
    desc = tomllib.loads((folder / CAMPAIGN_FILE).read_text()).get("description", "")
    out = [
        f"# Campaign report: {Path(meta['campaign']).stem}",
        "",
        f"{desc}",
        "",
        f"- campaign file: `{meta['campaign']}` (its copy: `{CAMPAIGN_FILE}`, SHA-256 `{meta['campaign_sha256'][:16]}…`)",
        f"- made by: {'; '.join(f'`{c}`' for c in meta['commands'])}, then `wheelleg campaign report {folder}`",
        f"- {len(rows)} runs: {len(samples)} robots (samples {samples[0]}–{samples[-1]}) × {len(scenarios)} scenarios; "
        f"{wall:.0f} s of run time",
        "",
    ]
    missing = len(samples) * len(scenarios) - len(rows)
    if missing > 0 or len(samples) < meta["samples"]:
        out += [f"**Incomplete:** {meta['samples']} samples were asked for; {len(rows)} runs are written.", ""]
    return out


def _rate_cells(passed: int, n: int) -> str:
    lo, hi = wilson_interval(passed, n)
    return f"{passed / n:.1%} | {lo:.1%} – {hi:.1%}" if n else "– | –"


def _rates(rows: list[dict], folder: Path) -> list[str]:
    by = defaultdict(list)
    for r in rows:
        by[r["scenario"]].append(r)
    n = len(rows)
    passed = sum(r["status"] == "pass" for r in rows)
    errors = sum(r["status"] == "error" for r in rows)
    robots = defaultdict(list)
    for r in rows:
        robots[r["sample"]].append(r["status"] == "pass")
    complete = [all(v) for v in robots.values() if len(v) == len(by)]
    lo, hi = wilson_interval(passed, n)
    rlo, rhi = wilson_interval(sum(complete), len(complete))
    out = [
        "## Success rate",
        "",
        f"**Overall: {passed} of {n} runs pass all their criteria: {passed / n:.1%} (95 % Wilson interval {lo:.1%} – {hi:.1%}).** "
        f"Errors (a run that raised; counted as not passing): {errors}.",
        "",
        f"Robots that pass every scenario: {sum(complete)} of {len(complete)}: "
        + (f"{sum(complete) / len(complete):.1%} ({rlo:.1%} – {rhi:.1%})." if complete else "–."),
        "",
        "| scenario | runs | pass | fail | error | success | 95 % interval | known failure (nominal robot) |",
        "|---|---:|---:|---:|---:|---:|---|---|",
    ]
    for name, rs in sorted(by.items()):
        c = Counter(r["status"] for r in rs)
        kf = next((r["known_failure"] for r in rs if r.get("known_failure")), None)
        out.append(f"| {name} | {len(rs)} | {c['pass']} | {c['fail']} | {c['error']} | {_rate_cells(c['pass'], len(rs))} | {kf or ''} |")
    out += ["", "![success rate per scenario](success_rate.png)", ""]
    _plot_rates(by, folder / "success_rate.png")
    return out + _beyond_floor(rows)


def _rise_margin(row: dict) -> float | None:
    """The run's recorded floor μ − d/h lying (wheelleg.sim.rise_bound), None where it was not measured."""
    return next((f["value"] for f in row["figures"] or [] if f["metric"] == RISE_MARGIN_METRIC), None)


def _beyond_floor(rows: list[dict]) -> list[str]:
    """The runs whose floor cannot raise their robot, counted apart: their stand-up criteria were recorded."""
    measured = [(r, m) for r in rows if (m := _rise_margin(r)) is not None]
    if not measured:
        return []
    beyond = [r for r, m in measured if m < 0.0]
    by = Counter(r["scenario"] for r in beyond)
    cells = "; ".join(f"{name} {k} of {sum(r['scenario'] == name for r, _ in measured)}" for name, k in sorted(by.items()))
    samples = ", ".join(str(r["sample"]) for r in beyond)
    return [
        f"**Beyond the floor's friction: {len(beyond)}** of the {len(measured)} runs that measured their rise bound "
        "(floor μ below d/h of the robot lying on its rear bumper, `rise_friction_margin` < 0: the wheels' friction "
        'cannot turn it up; the criteria marked `below_rise_bound = "recorded"` are recorded, not judged, there, and those '
        'marked `below_rise_bound = "only"` are judged there alone)' + (f": {cells} (samples {samples})." if beyond else "."),
        "",
    ]


def _criteria(rows: list[dict]) -> list[str]:
    out = ["## Failed criteria", "",
           "How often each criterion fails, per scenario (a run can fail several), of the runs that judged it: a criterion "
           'about the undisturbed robot (`when_pushed = "recorded"` in its scenario file) is recorded, not judged, on a '
           "pushed run.", "",
           "| scenario | criterion | failed | of judged runs | judged in |", "|---|---|---:|---:|---:|"]  # fmt: skip
    failed: dict[str, Counter] = defaultdict(Counter)
    judged: dict[str, Counter] = defaultdict(Counter)
    runs: Counter = Counter()
    for r in rows:
        runs[r["scenario"]] += 1
        for c in r["criteria"] or []:
            judged[r["scenario"]][c["label"]] += 1
            if not c["passed"]:
                failed[r["scenario"]][c["label"]] += 1
        if r["status"] == "error":
            failed[r["scenario"]]["(error: the run raised)"] += 1
            judged[r["scenario"]]["(error: the run raised)"] += 1
    for name in sorted(failed):
        for label, k in failed[name].most_common():
            n = judged[name][label]
            out.append(f"| {name} | {label} | {k} | {k / n:.0%} | {n} of {runs[name]} |")
    return out + [""]


def _parameters(rows: list[dict]) -> list[str]:
    keys = [k for k in rows[0] if k.startswith(("robot.", "plant.")) or k == "imu_seed"] + list(DISTURBANCE_COLUMNS)
    return [k for k in keys if _numeric(rows, k) is not None]


def _numeric(rows: list[dict], key: str) -> np.ndarray | None:
    vals = [r.get(key) for r in rows]
    if any(isinstance(v, str) for v in vals):
        return None
    return _values(rows, key)


def _values(rows: list[dict], key: str) -> np.ndarray:
    """A numeric column (NaN where missing); `_parameters` keeps only the keys this works for."""
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def _separation(rows: list[dict], params: list[str]) -> list[str]:
    failed = np.array([r["status"] != "pass" for r in rows])
    strata = np.array([r["scenario"] for r in rows])
    seps = [s for p in params if (s := stratified_separation(p, _values(rows, p), failed, strata)) is not None]
    seps.sort(key=lambda s: -s.strength)
    m = max(1, len(seps))
    out = [
        "## What separates failures from passes",
        "",
        "Rank AUC of each parameter between failing and passing runs of the same scenario (0.5: no separation; "
        "1 or 0: a threshold on it alone sorts every run), pooled over the scenarios as ΣU / Σ n_fail·n_pass; "
        "p: two-sided, from 2000 permutations of the verdicts within each scenario, Bonferroni-corrected for "
        f"{m} parameters (the smallest p 2000 permutations can show is 1/2001, here {m / 2001:.3f} corrected). "
        "`imu_seed` is a negative control (it only reseeds the sensor noise): it must not separate.",
        "",
        "| parameter | AUC | strength | failures at | p (corrected) |",
        "|---|---:|---:|---|---:|",
    ]
    for s in seps:
        out.append(f"| {s.parameter} | {s.auc:.3f} | {s.strength:.2f} | {s.direction} values | {_p(min(1.0, s.p_value * m))} |")
    out += [
        "",
        "Per scenario, the three strongest (AUC, Mann–Whitney p, Bonferroni-corrected):",
        "",
        "| scenario | fail / runs | parameters |",
        "|---|---:|---|",
    ]
    by = defaultdict(list)
    for r in rows:
        by[r["scenario"]].append(r)
    for name, rs in sorted(by.items()):
        f = np.array([r["status"] != "pass" for r in rs])
        ss = sorted((s for p in params if (s := separation(p, _values(rs, p), f)) is not None), key=lambda s: -s.strength)
        cells = ", ".join(f"{s.parameter} {s.auc:.2f} ({_p(min(1.0, s.p_value * m))})" for s in ss[:3]) or "– (all pass or all fail)"
        out.append(f"| {name} | {int(f.sum())} / {len(rs)} | {cells} |")
    return out + [""]


def _p(p: float) -> str:
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


def _parameter_plots(rows: list[dict], params: list[str], folder: Path) -> list[str]:
    out = ["## Where failures cluster", "",
           "Per parameter: left, every run (green pass, red fail) by scenario; right, the failure rate in "
           f"{BINS} equal-width bins of the parameter (per value for a parameter of ≤ 10 values) with its 95 % "
           "Wilson interval, all scenarios pooled.", ""]  # fmt: skip
    for p in params:
        name = "param_" + re.sub(r"[^A-Za-z0-9]+", "_", p).strip("_") + ".png"  # [i] would break Markdown links
        _plot_parameter(rows, p, folder / name)
        out.append(f"![{p}]({name})")
    return out + [""]


def _excess(c: dict) -> float:
    """How far a failed criterion missed, relative to its threshold (inf when the metric never happened)."""
    v, t = c["value"], c["threshold"]
    if c["op"] == "==" or v is None or not math.isfinite(v):
        return 1.0 if c["op"] == "==" else math.inf
    scale = max(abs(t), 1e-9)
    return (v - t) / scale if c["op"] == "<=" else (t - v) / scale


def _worst(rows: list[dict], campaign: str) -> list[str]:
    def badness(r: dict) -> tuple:
        fails = [c for c in (r["criteria"] or []) if not c["passed"]]
        return (r["status"] == "error", len(fails), sum(min(_excess(c), 1e6) for c in fails))

    worst = sorted((r for r in rows if r["status"] != "pass"), key=badness, reverse=True)[:WORST_RUNS]
    out = ["## Worst runs", "", "Errors first, then by the number of failed criteria and how far they missed (relative to the threshold).", "",
           "| run | failed criteria | drawn | re-run |", "|---|---|---|---|"]  # fmt: skip
    for r in worst:
        drawn = ", ".join(f"{k.split('.', 1)[-1]} {_fmt(r[k])}" for k in r if k.startswith(("robot.", "plant.")))
        drawn += f", pushes {int(r['push_count'] or 0)}"
        fails = "error: " + (r["error"] or "").strip().splitlines()[-1] if r["status"] == "error" else _failures(r)
        out.append(f"| {r['run_id']} | {fails} | {drawn} | `{rerun_command(campaign, r['scenario'], r['sample'])}` |")
    return out + [""]


def _failures(r: dict) -> str:
    parts = []
    for c in r["criteria"] or []:
        if not c["passed"]:
            value = "never" if c["value"] is not None and math.isinf(c["value"]) else _fmt(c["value"])
            parts.append(f"{c['label']}: {value} (needs {c['op']} {_fmt(c['threshold'])})")
    return "; ".join(parts)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _rerun_all(rows: list[dict], campaign: str) -> list[str]:
    out = ["## Every failing run", "", "Add `--video run.mp4` or `--plot run.png` to see it.", ""]
    by = defaultdict(list)
    for r in rows:
        if r["status"] != "pass":
            by[r["scenario"]].append(r)
    for name, rs in sorted(by.items()):
        out += [f"<details><summary>{name}: {len(rs)} runs</summary>", "", "```"]
        out += [rerun_command(campaign, r["scenario"], r["sample"]) for r in rs]
        out += ["```", "</details>", ""]
    return out


# -- plots ------------------------------------------------------------------------------------------
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_rates(by: dict[str, list[dict]], path: Path) -> None:
    plt = _pyplot()
    names = sorted(by)
    rates, los, his = [], [], []
    for n in names:
        k, total = sum(r["status"] == "pass" for r in by[n]), len(by[n])
        lo, hi = wilson_interval(k, total)
        rates.append(k / total)
        los.append(max(0.0, k / total - lo))  # rounding can put a bound a hair inside the rate
        his.append(max(0.0, hi - k / total))
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(names) + 1.2))
    y = np.arange(len(names))
    ax.barh(y, rates, xerr=[los, his], color="#4c78a8", capsize=3)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("success rate (95 % Wilson interval)")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _plot_parameter(rows: list[dict], p: str, path: Path) -> None:
    plt = _pyplot()
    values = _values(rows, p)
    failed = np.array([r["status"] != "pass" for r in rows])
    names = sorted({r["scenario"] for r in rows})
    idx = np.array([names.index(r["scenario"]) for r in rows])
    g = np.random.default_rng(0)  # fixed: the plot is reproducible
    jitter = g.uniform(-0.25, 0.25, len(rows))
    ok = np.isfinite(values)
    levels = np.unique(values[ok])
    discrete = len(levels) <= 10  # a choice: one point per value, spread sideways so both colours show
    x = values + (g.uniform(-0.2, 0.2, len(rows)) * (np.min(np.diff(levels)) if len(levels) > 1 else 1.0) if discrete else 0.0)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 0.3 * len(names) + 1.6), gridspec_kw={"width_ratios": [3, 2]})
    for mask, colour, label in ((~failed, _PASS, "pass"), (failed, _FAIL, "fail")):
        a.scatter(x[mask], idx[mask] + jitter[mask], s=8, c=colour, alpha=0.6, label=label, linewidths=0)
    a.set_yticks(range(len(names)), names, fontsize=7)
    a.invert_yaxis()
    a.set_xlabel(p)
    a.legend(loc="upper right", fontsize=7)
    edges = np.linspace(np.nanmin(values), np.nanmax(values), BINS + 1) if ok.any() else np.zeros(BINS + 1)
    groups = [(v, ok & (values == v)) for v in levels] if discrete else []
    for i in range(0 if discrete else BINS):
        last = i == BINS - 1
        groups.append(
            (0.5 * (edges[i] + edges[i + 1]), ok & (values >= edges[i]) & ((values <= edges[i + 1]) if last else (values < edges[i + 1])))
        )
    centres: list[float] = []
    rate: list[float] = []
    err: list[list[float]] = [[], []]
    for centre, m in groups:
        if m.sum() == 0:
            continue
        k = int(failed[m].sum())
        lo, hi = wilson_interval(k, int(m.sum()))
        centres.append(centre)
        rate.append(k / m.sum())
        err[0].append(max(0.0, k / m.sum() - lo))
        err[1].append(max(0.0, hi - k / m.sum()))
    b.errorbar(centres, rate, yerr=err, fmt="o-", color=_FAIL, capsize=3)
    b.set_ylim(0, 1)
    b.set_xlabel(p)
    b.set_ylabel("failure rate")
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


__all__ = ["REPORT_FILE", "Separation", "write_report"]
