"""The software-in-the-loop harness: MuJoCo physics, an emulated robot (plant), the controller, scenarios.

- `Simulation`: the closed loop around the emulated robot (Rust, rust/sil; the controller only sees it);
- `Log`: what a run recorded (named arrays, .npz);
- `load_scenario` / `run_scenario`: scenarios as TOML data (python/wheelleg/scenarios/);
- `metrics.METRICS`: the figures a scenario can judge.
"""

from wheelleg.sim.log import Log
from wheelleg.sim.plant import ImuNoise
from wheelleg.sim.scenario import Scenario, ScenarioError, ScenarioResult, load_scenario, run_scenario, scenario_paths
from wheelleg.sim.simulation import COMMAND_FIELDS, Simulation, ZeroController

__all__ = [
    "COMMAND_FIELDS",
    "ImuNoise",
    "Log",
    "Scenario",
    "ScenarioError",
    "ScenarioResult",
    "Simulation",
    "ZeroController",
    "load_scenario",
    "run_scenario",
    "scenario_paths",
]
