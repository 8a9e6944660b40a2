"""Run a scenario in slices so a caller can follow it (progress bars); the same run as `wheelleg.sim.run_scenario`.

`run_scenario` runs from event to event in one call; this runs the same
events on the same Simulation but also stops every `slice_s` of simulated
time to report progress. Stopping between control periods changes nothing
(tests/cli/test_runner.py checks the Logs are identical).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

from wheelleg.sim import Log, Scenario, Simulation
from wheelleg.sim.scenario import ScenarioResult, evaluate


def run(
    sc: Scenario, seed: int = 0, progress: Callable[[float, float], None] | None = None, slice_s: float = 0.25
) -> ScenarioResult:
    """Run and judge `sc`; progress(simulated_s, duration_s) after every slice."""
    wall0 = time.perf_counter()
    sim = Simulation(sc.scene, control_hz=sc.control_hz, seed=seed, noise=sc.noise, latency=sc.latency_periods)
    sim.reset(sc.keyframe)
    hz = sc.control_hz
    # (control period, order, action): file order at equal times, as run_scenario does
    events: list[tuple[int, int, Callable[[], None]]] = []
    for c in sc.commands:
        events.append((round(c.t_s * hz), len(events), functools.partial(sim.set_command, c.ramp_s, **c.fields)))
    for d in sc.disturbances:
        events.append((round(d.t_s * hz), len(events), functools.partial(_disturb, sim, d)))
    events.sort(key=lambda e: (e[0], e[1]))
    end = round(sc.duration_s * hz)
    step = max(1, round(slice_s * hz))
    logs: list[Log] = []
    done = 0

    def advance_to(k: int) -> None:
        nonlocal done
        while done < k:
            n = min(step - done % step, k - done)
            logs.append(sim.run(n / hz))
            done += n
            if progress is not None:
                progress(done / hz, sc.duration_s)

    for k, _, apply in events:
        advance_to(k)
        apply()
    advance_to(end)
    log = Log.concat(logs)
    log.meta["scenario"] = sc.name
    result = evaluate(sc, log, seed)
    result.wall_time_s = time.perf_counter() - wall0
    return result


def _disturb(sim: Simulation, d) -> None:
    if d.kind == "push":
        sim.apply_impulse(d.vector, d.duration_s, d.body)
    elif d.kind == "force":
        sim.apply_force(d.vector, d.duration_s, d.body)
    else:
        sim.set_friction_patch(d.x_min_m, d.x_max_m, d.friction)
