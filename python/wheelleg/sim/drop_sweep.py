"""Platform drops and curbs beyond the scenario files: every s12 platform height and every s20
curb height at roll-off speeds 0.2-1.5 m/s, several IMU-noise seeds each, judged by the criteria
of the height's scenario file (s12: lands and recovers; s20: also no body contact)
(`wheelleg sweep --markdown results/drop_sweep.md`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from wheelleg import model as wm
from wheelleg.sim.scenario import (
    Check,
    CommandEvent,
    Scenario,
    ScenarioResult,
    load_scenario,
    run_scenario,
    scenario_events,
    scenario_simulation,
)

#: height (cm, as in the scene names) -> the scenario file whose criteria judge it
BASES = {
    "010": "s20a_curb_010_v05",
    "015": "s20b_curb_015_v05",
    "030": "s12_drop_030_v05",
    "050": "s12_drop_050_v05",
    "100": "s12_drop_100_v05",
}
HEIGHTS = tuple(BASES)
SPEEDS_M_S = (0.2, 0.3, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9, 1.0, 1.25, 1.5)
SEEDS = range(6)
#: Distance driven at the sweep's speed before the stop ramp (m): the base files drive 2.2 s at
#: 0.5 m/s; slower, the drive is lengthened (and everything after it shifted) so that the wheels
#: roll off the edge (0.6 m ahead) at the full speed rather than while stopping.
DRIVE_M = 1.1


def at_speed(name: str, speed_m_s: float) -> Scenario:
    """The scenario with its drive speed replaced; the stop ramp (and every event and window after
    the drive's start) moved later where the drive at that speed needs longer than the file's."""
    sc = load_scenario(name)
    drive = [c for c in sc.commands if c.fields.get("speed_m_s", 0.0) != 0.0]
    stop = [c for c in sc.commands if "speed_m_s" in c.fields and c.fields["speed_m_s"] == 0.0]
    start_s, stop_s = drive[0].t_s, stop[0].t_s
    shift_s = max(0.0, start_s + DRIVE_M / speed_m_s - stop_s)

    def later(t_s: float) -> float:
        return t_s + shift_s if t_s > start_s else t_s

    cmds = tuple(
        CommandEvent(later(c.t_s), {k: (speed_m_s if k == "speed_m_s" and v != 0.0 else v) for k, v in c.fields.items()}, c.ramp_s)
        for c in sc.commands
    )

    def window(c: Check) -> Check:
        return dataclasses.replace(c, window_s=(later(c.window_s[0]), later(c.window_s[1])))

    return dataclasses.replace(
        sc,
        commands=cmds,
        duration_s=sc.duration_s + shift_s,
        criteria=tuple(window(c) for c in sc.criteria),
        figures=tuple(window(c) for c in sc.figures),
        known_failure=None,
        name=f"{sc.name}@{speed_m_s:g}",
    )


#: A cell lands when at least this many of its seeds pass (the issue's 5 of 6).
LANDS = 5
#: Figures every cell below LANDS reports, the seeds' range of each: how close the robot gets.
CLOSEST = ("max_abs_pitch_deg", "body_contact_s")


#: The scenes' raised block (platform or curb) whose front edge the robot rolls off.
EDGE_GEOM = "platform"
#: The robot's rear-most geom, the one a slow roll-off lands on the edge (its overhang behind the hips).
REAR_GEOM = "bumper_rear"
#: How long after the lift-off the first-contact probe looks (s): past every landing's first bounce.
PROBE_AFTER_S = 1.0
#: Before the lift-off the probe steps this many control periods at a time while both wheels carry
#: more than PROBE_LOADED_FRACTION of their static load (half the robot's weight; off the edge at
#: 0.6 m/s the last period above 0.85 of it comes 20 ms before the lift-off).
PROBE_CHUNK = 5
PROBE_LOADED_FRACTION = 0.85
#: A contact within this of the edge's line (m, x) and of its top (z) is on the edge's corner (the
#: bumper's capsule, 12 mm in radius, touching the corner reports its contact up to ~7 mm down the face).
EDGE_BAND_M = 0.01


@dataclasses.dataclass(frozen=True)
class FirstContact:
    """A roll-off's mechanism, from MuJoCo's contacts: the first robot geom other than a wheel that
    touches the scene after the lift-off (both wheels' truth normal force 0), where and when, and
    where the rear bumper was at the lift-off."""

    geom: str
    #: time from the lift-off (s)
    after_liftoff_s: float
    #: the contact's x minus the edge's (m): < 0 on the platform's (curb's) side of the edge
    from_edge_m: float
    #: the edge's top minus the contact's z (m): ~0 on the top or its corner, > 0 down its vertical face
    below_top_m: float
    #: truth forward speed of the base at the lift-off (m/s)
    liftoff_speed_m_s: float
    #: at the lift-off, the rear bumper's rear-most point behind the edge (m)
    rear_behind_edge_m: float
    #: at the lift-off, the rear bumper's lowest point above the edge's top (m)
    rear_above_top_m: float

    def describe(self) -> str:
        if self.from_edge_m < -EDGE_BAND_M and self.below_top_m < EDGE_BAND_M:
            where = f"on the top {-self.from_edge_m * 100:.1f} cm before the edge"
        elif self.from_edge_m > EDGE_BAND_M:
            where = f"{self.from_edge_m * 100:.1f} cm past the edge, {self.below_top_m * 100:.1f} cm below its top"
        elif self.below_top_m < EDGE_BAND_M:
            where = "on the edge's corner"
        else:
            where = f"on the face {self.below_top_m * 100:.1f} cm below the top"
        return (
            f"{self.geom} {where}, {self.after_liftoff_s:.3f} s after the lift-off (then, at {self.liftoff_speed_m_s:.2f} m/s, "
            f"the rear bumper {self.rear_behind_edge_m * 100:.1f} cm behind the edge, {self.rear_above_top_m * 100:.1f} cm above its top)"
        )


def first_contact(height: str, speed_m_s: float, seed: int, controller: object = None) -> FirstContact | None:
    """The sweep's run of (height, speed, seed), stepped one control period at a time around the
    roll-off, up to its first body contact after the lift-off (None: none within PROBE_AFTER_S)."""
    sc = at_speed(BASES[height], speed_m_s)
    sim = scenario_simulation(sc, seed, controller)
    m, d = sim.model, sim.data
    edge = m.geom(EDGE_GEOM)
    edge_x, top_z = float(edge.pos[0] + edge.size[0]), float(edge.pos[2] + edge.size[2])
    rear = m.geom(REAR_GEOM).id
    rear_r = float(m.geom_size[rear][0])
    scene = {g for g in range(m.ngeom) if m.geom_bodyid[g] == 0}
    wheels = {m.geom(f"{side}_wheel").id for side in wm.SIDES}
    static_n = 0.5 * float(np.sum(m.body_mass)) * float(-m.opt.gravity[2])
    drive_s = min(c.t_s for c in sc.commands if c.fields.get("speed_m_s", 0.0) != 0.0)
    hz = sc.control_hz
    events, k, end = scenario_events(sim, sc), 0, round(sc.duration_s * hz)
    liftoff: tuple[float, float, float, float] | None = None
    loaded = True  # both wheels well on the ground: step PROBE_CHUNK periods at a time
    while k < end:
        while events and events[0][0] <= k:
            events.pop(0)[1]()
        n = min(PROBE_CHUNK if loaded and liftoff is None else 1, (events[0][0] if events else end) - k)
        log = sim.run(n / hz)
        k += n
        fn = log["truth_normal_force_n"]
        loaded = bool(np.all(fn[-1] > PROBE_LOADED_FRACTION * static_n))
        started = [t > drive_s for t in log.time_s]
        off = np.flatnonzero(np.all(fn <= 0.0, axis=1) & np.asarray(started))
        if liftoff is None and off.size:
            rx, rz = float(d.geom_xpos[rear][0]), float(d.geom_xpos[rear][2])
            i = int(off[0])
            liftoff = (float(log.time_s[i]), float(log["truth_forward_vel_m_s"][i]), edge_x - (rx - rear_r), rz - rear_r - top_z)
        if liftoff is None:
            continue
        t_s = float(log.time_s[-1])
        if t_s - liftoff[0] > PROBE_AFTER_S:
            return None
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            robot = g2 if g1 in scene else g1
            if (g1 in scene) != (g2 in scene) and robot not in wheels:
                return FirstContact(m.geom(robot).name, t_s - liftoff[0], float(c.pos[0]) - edge_x, top_z - float(c.pos[2]), *liftoff[1:])
    return None


@dataclasses.dataclass(frozen=True)
class Cell:
    """One (height, speed) of the sweep over its seeds: how many passed, which criteria failed
    on how many seeds, and each figure's (metric → label, unit, lowest, highest) over the seeds;
    below LANDS, the first failing seed's first body contact (`first_contact`), if any."""

    passed: int
    failed: dict[str, int]
    figures: dict[str, tuple[str, str, float, float]]
    contact: tuple[int, FirstContact] | None = None

    @staticmethod
    def of(results: Sequence[ScenarioResult]) -> Cell:
        failed: dict[str, int] = {}
        for r in results:
            for f in r.failures:
                failed[f.label] = failed.get(f.label, 0) + 1
        figures: dict[str, tuple[str, str, float, float]] = {}
        for r in results:
            for f in r.figures:
                if f.error is None and f.unit != "bool":
                    label, unit, lo, hi = figures.get(f.check.metric, (f.label, f.unit, f.value, f.value))
                    figures[f.check.metric] = (label, unit, min(lo, f.value), max(hi, f.value))
        return Cell(sum(r.passed for r in results), failed, figures)

    def explanation(self, n_seeds: int) -> str:
        """What fails, on how many seeds, and the closest the robot gets (the seeds' range)."""
        fails = ", ".join(f"{label} {n}/{n_seeds}" for label, n in sorted(self.failed.items(), key=lambda kv: -kv[1]))
        shown = [m for m in CLOSEST if m in self.figures]
        near = "; ".join(f"{self.figures[m][0]} {_span(*self.figures[m][1:])}" for m in shown)
        touch = "" if self.contact is None else f"; first body contact (seed {self.contact[0]}): {self.contact[1].describe()}"
        return f"fails: {fails or 'nothing'}" + (f"; {near}" if near else "") + touch


def _span(unit: str, lo: float, hi: float) -> str:
    u = "" if unit == "1" else f" {unit}"
    return f"{lo:.3g}{u}" if lo == hi else f"{lo:.3g}-{hi:.3g}{u}"


def sweep_cells(
    heights: Sequence[str] = HEIGHTS, speeds_m_s: Sequence[float] = SPEEDS_M_S, seeds: Sequence[int] = SEEDS
) -> dict[tuple[str, float], Cell]:
    """(height, speed) → the cell's runs over `seeds`, judged by the height's scenario file; a cell
    below LANDS of them also gets its first failing seed's first body contact (`first_contact`)."""
    cells: dict[tuple[str, float], Cell] = {}
    for h in heights:
        for v in speeds_m_s:
            results = [run_scenario(at_speed(BASES[h], v), seed=s) for s in seeds]
            cell = Cell.of(results)
            failing = [s for s, r in zip(seeds, results) if not r.passed]
            if cell.passed * len(SEEDS) < LANDS * len(seeds) and failing:
                touch = first_contact(h, v, failing[0])
                cell = dataclasses.replace(cell, contact=None if touch is None else (failing[0], touch))
            cells[h, v] = cell
    return cells


def landed(cells: dict[tuple[str, float], Cell]) -> dict[tuple[str, float], int]:
    """(height, speed) → how many seeds passed."""
    return {k: c.passed for k, c in cells.items()}


def sweep(
    heights: Sequence[str] = HEIGHTS, speeds_m_s: Sequence[float] = SPEEDS_M_S, seeds: Sequence[int] = SEEDS
) -> dict[tuple[str, float], int]:
    """(height, speed) → how many of the seeds pass every criterion of the height's scenario."""
    return landed(sweep_cells(heights, speeds_m_s, seeds))


def markdown(landed: dict[tuple[str, float], int], n_seeds: int, command: str, cells: dict[tuple[str, float], Cell] | None = None) -> str:
    heights = sorted({h for h, _ in landed})
    speeds = sorted({v for _, v in landed})
    lines = [
        "# Platform drops and curbs: roll-off speed x height x seed",
        "",
        f"Written by `{command}`. Runs of the s12 (platform) and s20 (curb, no body contact)",
        f"scenarios that pass all their criteria, of {n_seeds} IMU-noise seeds, per roll-off speed.",
        "",
        "| platform | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |",
        "|---|" + "---|" * len(speeds),
    ]
    for h in heights:
        lines.append(f"| {int(h) / 100:.2f} m | " + " | ".join(f"{landed[h, v]}/{n_seeds}" for v in speeds) + " |")
    short = sorted(k for k in (cells or {}) if landed[k] * len(SEEDS) < LANDS * n_seeds)
    if cells and short:
        lines += [
            "",
            f"Cells below {LANDS}/{len(SEEDS)}: the criteria that fail (seeds) and the closest the robot gets (range over the seeds).",
            "",
        ]
        lines += [f"- {int(h) / 100:.2f} m at {v:g} m/s ({landed[h, v]}/{n_seeds}): {cells[h, v].explanation(n_seeds)}" for h, v in short]
    return "\n".join(lines) + "\n"


def parse_markdown(text: str) -> dict[tuple[str, float], int]:
    """The cells of a table `markdown` wrote: (height, speed) → seeds landed."""
    rows = [ln for ln in text.splitlines() if ln.startswith("| ")]
    speeds = [float(c.split()[0]) for c in rows[0].strip("| ").split(" | ")[1:]]
    out: dict[tuple[str, float], int] = {}
    for ln in rows[1:]:
        cells = ln.strip("| ").split(" | ")
        h = f"{round(float(cells[0].split()[0]) * 100):03d}"
        for v, c in zip(speeds, cells[1:]):
            out[h, v] = int(c.split("/")[0])
    return out
