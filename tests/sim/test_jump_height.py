"""The jump clears what it is for and no more (issue 17, s13's part (d)).

Run to the legs' extension stop at the hips' limit, the nominal robot's wheels cleared 0.26-0.27 m
where s13/s14/s15 ask 0.15 m: a longer flight than needed, which drifts further, lands harder and
pitches more. The thrust now ends once the legs' extension speed gives the take-off speed the
clearance asked needs (`JumpConfig::clearance_m` + `clearance_margin_m`, controller/jump_height.rs);
a robot too weak to reach it thrusts to the stop as before. The margin is sized on the robots the
cut leaves least: light, strong and of low latency (the thrust's cut arrives soonest, and the
take-off speed comes from the parameter file's masses). From the second jump on, the cut is sized by
the robot's own flights (clearance, #17: `jump_height::HeightLearner`).
"""

from __future__ import annotations

from pathlib import Path

from wheelleg.campaign import load_campaign, make_run
from wheelleg.sim import load_scenario, run_scenario

DEFAULT_CAMPAIGN = Path(__file__).resolve().parent / "campaign_robots_default.toml"  # the default campaign, frozen
CLEARANCE_ASKED_M = 0.15  # s13's criterion, the seed's 15 cm obstacles
# the nominal robot: 0.264-0.272 m to the stop, 0.21 m now
NOMINAL_CLEARANCE_MAX_M = 0.24


def _clearances(result) -> list[float]:
    values = [f.value for f in result.figures if f.label.endswith("wheel clearance")]
    assert len(values) == 5, f"{len(values)} jumps judged"
    return values


def test_the_nominal_robot_jumps_no_higher_than_the_clearance_needs():
    result = run_scenario(load_scenario("s13_jump_in_place"), seed=0)
    clear = _clearances(result)
    assert min(clear) >= CLEARANCE_ASKED_M, f"clearances {clear}"
    assert max(clear) <= NOMINAL_CLEARANCE_MAX_M, f"clearances {clear}: the thrust ran to the stop"
    assert result.passed, [f"{f.label} {f.value_text()}" for f in result.failures]


def test_the_robots_the_cut_leaves_least_still_clear_the_height():
    # robot 4: light (body x0.86, 0.09 kg payload), 0.7 ms of latency: its thrust is cut soonest
    # (0.159-0.17 m); robot 27: weak hips (x0.89) at 0.6 ms, thrusting to the stop (0.185 m, as before)
    campaign = load_campaign(DEFAULT_CAMPAIGN)
    for sample in (4, 27):
        run = make_run(campaign, sample, "s13_jump_in_place")
        clear = _clearances(run_scenario(run.scenario, seed=run.imu_seed))
        assert min(clear) >= CLEARANCE_ASKED_M, f"robot {sample}: clearances {clear} ({run.params})"


def test_a_robot_that_rises_higher_than_aimed_learns_to_jump_lower():
    # robot 11: 0.24 m at each of its five jumps when every cut came from the parameter file's
    # prediction (main before clearance, #17: 0.241 0.235 0.234 0.236 0.235); timed flights bring the
    # later jumps down toward the 0.165 m aimed at (0.241 0.212 0.184 0.182 0.182)
    campaign = load_campaign(DEFAULT_CAMPAIGN)
    run = make_run(campaign, 11, "s13_jump_in_place")
    clear = _clearances(run_scenario(run.scenario, seed=run.imu_seed))
    assert min(clear) >= CLEARANCE_ASKED_M, f"clearances {clear}"
    assert max(clear[3:]) <= clear[0] - 0.03, f"clearances {clear}: the later jumps were not sized lower"
