"""Campaigns (wheelleg.campaign): files validated with file/key/value errors, runs that are pure functions of
(campaign, sample, scenario), the smoke campaign on the local pool and on a real local Ray with identical rows,
--resume after an interruption, errors recorded as errors, the re-run command, the report's statistics."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from wheelleg import cli
from wheelleg.campaign import CampaignError, ResultsDir, load_campaign, make_run, run_campaign, wilson_interval
from wheelleg.campaign.results import VOLATILE_COLUMNS, compare
from wheelleg.campaign.stats import separation, stratified_separation
from wheelleg.sim.scenario import SCENARIO_DIR, ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "campaigns" / "smoke.toml"
DEFAULT = ROOT / "campaigns" / "default.toml"


def _rows(folder: Path) -> dict[str, dict]:
    """Rows by run_id without the columns that legitimately differ between executions."""
    return {r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in ResultsDir(folder).read().to_pylist()}


@pytest.fixture(scope="module")
def smoke_local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke") / "local"
    tally = run_campaign(SMOKE, out, backend="local", jobs=2, progress=False)
    campaign = load_campaign(SMOKE)
    assert tally.done == campaign.samples * len(campaign.scenarios)
    return out


# -- files ------------------------------------------------------------------------------------------
def test_shipped_campaigns_load():
    for path in (SMOKE, DEFAULT):
        c = load_campaign(path)
        assert c.samples >= 1 and c.scenarios
    d = load_campaign(DEFAULT)
    assert {s.name for s in d.scenarios} >= {"s01_stand_up", "s02_balance_rest", "s03_drive", "s13_jump_in_place"}


GOOD = 'description = "x"\nscenarios = ["s02_balance_rest"]\nsamples = 2\nseed = 1\n'


@pytest.mark.parametrize(
    ("text", "key", "value"),
    [
        (GOOD.replace("samples = 2", "samples = 0"), "samples", "0"),
        (GOOD.replace('["s02_balance_rest"]', '["s99_nothing"]'), r"scenarios\[0\]", "'s99_nothing'"),
        (GOOD + '[robot]\nbody_mass_scale = { dist = "uniform", low = 0.85, high = 99.0 }\n', "robot.body_mass_scale", "99.0"),
        (GOOD + "[robot]\nmass = 1.0\n", "robot.mass", "1.0"),
        (GOOD + '[robot]\nfloor_friction = { dist = "gaussian", low = 0.4, high = 1.2 }\n', "robot.floor_friction.dist", "'gaussian'"),
        (GOOD + '[robot]\nfloor_friction = { dist = "uniform", low = 1.2, high = 0.4 }\n', "robot.floor_friction.high", "0.4"),
        (GOOD + '[plant]\nlatency_periods = { dist = "choice", values = [1, -2] }\n', "plant.latency_periods", "-2"),
        (
            GOOD + '[plant]\nlatency_periods = { dist = "normal", mean = 1, std = 1, low = 0, high = 3 }\n',
            "plant.latency_periods.dist",
            "'normal'",
        ),
        (GOOD + "[plant]\nlatency_s = 0.5\n", "plant.latency_s", "0.5"),
        (GOOD + '[plant]\nhip_current_tau_s = { dist = "uniform", low = 0.0, high = 0.1 }\n', "plant.hip_current_tau_s", "0.1"),
        (
            GOOD + '[plant]\nimu_misalignment_rad = { dist = "uniform", low = 0.0, high = 0.5 }\n',
            "plant.imu_misalignment_rad",
            r"\[0.5, 0.5, 0.5\]",
        ),
        (GOOD + "[pushes]\nforce_n = [15.0, 5.0]\nduration_s = [0.05, 0.1]\ninterval_s = [1.0, 3.0]\n", r"pushes.force_n\[1\]", "5.0"),
        (
            GOOD + "[pushes]\nforce_n = [5.0, 15.0]\nduration_s = [0.05, 0.1]\ninterval_s = [1.0, 3.0]\nprobability = 2.0\n",
            "pushes.probability",
            "2.0",
        ),
        (
            GOOD + '[commands]\nscenarios = ["s02_balance_rest"]\ninterval_s = [1.0, 2.0]\nspeed_m_s = [-3.0, 1.0]\n',
            "commands.speed_m_s",
            r"\[-3.0, 1.0\]",
        ),
        (GOOD + 'imu_seed = { dist = "loguniform", low = 1, high = 9 }\n', "imu_seed.dist", "'loguniform'"),
    ],
)
def test_bad_campaign_names_file_key_and_value(tmp_path, text, key, value):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CampaignError, match=rf"{re.escape(str(path))}: {key}: .*\(got {value}\)"):
        load_campaign(path)


def test_bad_campaign_on_the_command_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace("seed = 1", "seed = -1"))
    assert cli.main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    assert f"{path}: seed: must be a whole number >= 0 (got -1)" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- runs are pure ----------------------------------------------------------------------------------
def test_a_run_is_a_pure_function_of_campaign_sample_and_scenario():
    c = load_campaign(DEFAULT)
    a, b = make_run(c, 7, "s03_drive"), make_run(load_campaign(DEFAULT), 7, "s03_drive")
    assert a == b
    # sample 7 is one robot: the same draw in every scenario; the IMU seed and pushes are per run
    other = make_run(c, 7, "s02_balance_rest")
    robot = {k: v for k, v in a.params.items() if k.startswith(("robot.", "plant."))}
    assert robot == {k: v for k, v in other.params.items() if k.startswith(("robot.", "plant."))}
    assert a.imu_seed != other.imu_seed
    assert make_run(c, 8, "s03_drive").params != a.params
    # the draws respect the file's ranges
    for k in range(40):
        run = make_run(c, k, "s13_jump_in_place")
        assert 0.85 <= run.params["robot.body_mass_scale"] <= 1.15
        assert 0.0005 <= run.params["plant.latency_s"] <= 0.006
        assert run.scenario.plant_model.latency_s == run.params["plant.latency_s"]
        off = run.scenario.plant_model.imu_misalignment_rad
        assert off == tuple(run.params[f"plant.imu_misalignment_rad[{i}]"] for i in range(3)) and max(map(abs, off)) <= 0.0349
        assert run.scenario.robot.payload_kg == run.params["robot.payload_kg"]
        for p in run.pushes:
            assert 5.0 <= np.linalg.norm(p.vector) <= 15.0 and 0.05 <= p.duration_s <= 0.15 and p.t_s >= 1.5


def test_plant_models_are_randomized_like_any_plant_key(tmp_path):
    """The imperfection models (wheelleg.sim.plant_model) are [plant] keys: a campaign draws them per robot and
    the run's scenario carries them in its PlantModel; a list key is a plain value."""
    path = tmp_path / "models.toml"
    path.write_text(
        GOOD.replace('["s02_balance_rest"]', '["s02_balance_rest", "s03_drive"]')
        + "[plant]\n"
        + 'hip_current_tau_s = { dist = "uniform", low = 0.0001, high = 0.00075 }\n'
        + 'hip_torque_reading_gain = { dist = "normal", mean = 1.0, std = 0.03, low = 0.9, high = 1.1 }\n'
        + 'latency_s = { dist = "uniform", low = 0.0005, high = 0.006 }\n'
        + "hip_encoder_offset_rad = [0.01, 0.0, -0.01, 0.0]\n"
    )
    c = load_campaign(path)
    for k in range(10):
        run = make_run(c, k, "s03_drive")
        pm = run.scenario.plant_model
        assert 0.0001 <= pm.hip_current_tau_s <= 0.00075 and pm.hip_current_tau_s == run.params["plant.hip_current_tau_s"]
        assert 0.9 <= pm.hip_torque_reading_gain <= 1.1 and 0.0005 <= pm.latency_s <= 0.006
        assert pm.hip_encoder_offset_rad == (0.01, 0.0, -0.01, 0.0) and "plant.hip_encoder_offset_rad" not in run.params
        # one robot: the same draw in every scenario
        assert make_run(c, k, "s02_balance_rest").scenario.plant_model == pm
    assert make_run(c, 1, "s03_drive").scenario.plant_model != make_run(c, 2, "s03_drive").scenario.plant_model


def test_a_vector_key_distribution_draws_each_element_alone(tmp_path):
    """hip_encoder_offset_rad / imu_misalignment_rad / [robot] imu_offset_m with one distribution: every element
    drawn from its own stream within the range, recorded as key[i]; the range is checked as the key's."""
    path = tmp_path / "vectors.toml"
    path.write_text(
        GOOD
        + '[robot]\nimu_offset_m = { dist = "uniform", low = -0.005, high = 0.005 }\n'
        + '[plant]\nhip_encoder_offset_rad = { dist = "uniform", low = -0.0349, high = 0.0349 }\n'
    )
    c = load_campaign(path)
    assert [p for p in c.parameters if "[" in p] == [f"robot.imu_offset_m[{i}]" for i in range(3)] + [
        f"plant.hip_encoder_offset_rad[{i}]" for i in range(4)
    ]
    for k in range(5):
        run = make_run(c, k, "s02_balance_rest")
        off = run.scenario.plant_model.hip_encoder_offset_rad
        assert len(set(off)) == 4 and all(abs(v) <= 0.0349 for v in off)
        assert off == tuple(run.params[f"plant.hip_encoder_offset_rad[{i}]"] for i in range(4))
        assert run.scenario.robot is not None and all(abs(v) <= 0.005 for v in run.scenario.robot.imu_offset_m)
    path.write_text(GOOD + '[plant]\nhip_encoder_offset_rad = { dist = "uniform", low = -0.5, high = 0.0 }\n')
    with pytest.raises(CampaignError, match=r"plant.hip_encoder_offset_rad: must be 4 numbers, each in \[-0.2, 0.2\]"):
        load_campaign(path)


def test_pushes_reach_about_half_of_the_runs_and_commands_stay_in_range(tmp_path):
    c = load_campaign(DEFAULT)
    pushed = [bool(make_run(c, k, "s02_balance_rest").pushes) for k in range(200)]
    assert 0.4 < np.mean(pushed) < 0.6
    path = tmp_path / "cmd.toml"
    path.write_text(
        GOOD
        + '[commands]\nscenarios = ["s02_balance_rest"]\ninterval_s = [1.0, 2.0]\nspeed_m_s = [-1.0, 1.0]\nyaw_rate_rad_s = [-1.0, 1.0]\n'
    )
    run = make_run(load_campaign(path), 0, "s02_balance_rest")
    assert len(run.commands) >= 4
    for cmd in run.commands:
        assert -1.0 <= cmd.fields["speed_m_s"] <= 1.0 and -1.0 <= cmd.fields["yaw_rate_rad_s"] <= 1.0


def test_a_pushed_run_records_the_criteria_about_the_undisturbed_robot():
    c = load_campaign(DEFAULT)
    runs = [make_run(c, k, "s02_balance_rest") for k in range(8)]
    pushed = next(r for r in runs if r.pushes)
    calm = next(r for r in runs if not r.pushes)
    marked = {x.label for x in calm.scenario.criteria if x.when_pushed == "recorded"}
    assert "drift" in marked and "no fall" not in marked
    assert {x.label for x in pushed.scenario.criteria} == {x.label for x in calm.scenario.criteria} - marked
    recorded = {x.label: x for x in pushed.scenario.figures if x.label in marked}
    assert set(recorded) == marked and all(x.op is None for x in recorded.values())


def test_bad_when_pushed_names_file_key_and_value(tmp_path):
    text = (SCENARIO_DIR / "s02_balance_rest.toml").read_text().replace('when_pushed = "recorded"', 'when_pushed = "skipped"', 1)
    path = tmp_path / "s02.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=rf"{re.escape(str(path))}: criterion\[\d\]\.when_pushed: .*'skipped'"):
        load_scenario(path)


# -- backends, resume, errors -----------------------------------------------------------------------
def test_smoke_rows(smoke_local):
    rows = _rows(smoke_local)
    c = load_campaign(SMOKE)
    assert set(rows) == {f"{s.name}/{k}" for k in range(c.samples) for s in c.scenarios}
    for r in rows.values():
        assert r["status"] in ("pass", "fail") and r["error"] is None, r["error"]
        assert r["passed"] == (r["status"] == "pass") == all(cr["passed"] for cr in r["criteria"])
        assert r["criteria"] and all(np.isfinite(cr["value"]) or np.isinf(cr["value"]) for cr in r["criteria"])
        assert set(c.parameters) <= set(r)


def test_smoke_on_ray_gives_the_same_rows(smoke_local, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    run_campaign(SMOKE, out, backend="ray", jobs=2, progress=False)
    import ray

    assert not ray.is_initialized()  # the campaign started its local Ray and shut it down
    assert _rows(out) == _rows(smoke_local)
    assert compare(ResultsDir(out), ResultsDir(smoke_local)) == []
    workers = {r["worker"] for r in ResultsDir(out).read().to_pylist()}
    assert len(workers) >= 2  # the runs were spread over Ray worker processes


def test_interrupted_campaign_resumes_to_the_same_result(smoke_local, tmp_path):
    out = tmp_path / "resumed"
    run_campaign(SMOKE, out, jobs=1, progress=False, stop_after=5)
    assert len(_rows(out)) == 5
    with pytest.raises(ValueError, match="not empty: --resume"):
        run_campaign(SMOKE, out, jobs=1, progress=False)
    tally = run_campaign(SMOKE, out, jobs=2, progress=False, resume=True)
    assert tally.done == len(_rows(smoke_local)) - 5
    assert _rows(out) == _rows(smoke_local)
    assert len(ResultsDir(out).meta()["commands"]) == 2


def test_a_run_that_raises_is_an_error_with_its_traceback(tmp_path):
    path = tmp_path / "raises.toml"
    # payload_x_m within the key's sane range but off the top plate: refused when the model is built
    path.write_text(GOOD.replace("samples = 2", "samples = 1") + "[robot]\npayload_kg = 0.5\npayload_x_m = 0.9\n")
    run_campaign(path, tmp_path / "out", jobs=1, progress=False)
    (row,) = ResultsDir(tmp_path / "out").read().to_pylist()
    assert row["status"] == "error" and row["passed"] is False
    assert "Traceback" in row["error"] and "over the top plate" in row["error"]


def test_ray_backend_without_ray_says_how_to_install(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert cli.main(["campaign", str(SMOKE), "--backend", "ray", "--out", str(tmp_path / "o")]) == 2
    assert 'pip install "wheelleg[ray]"' in capsys.readouterr().err


def test_rerun_command_reproduces_the_run(smoke_local, capsys):
    row = _rows(smoke_local)["s03_drive/2"]
    code = cli.main(["run", "s03_drive", "--campaign", str(SMOKE), "--sample", "2"])
    out = capsys.readouterr().out
    assert code == (0 if row["passed"] else 1)
    for cr in row["criteria"]:
        line = next(ln for ln in out.splitlines() if ln.strip().startswith(cr["label"]))
        assert f"{cr['value']:.4g}" in line, (line, cr)


# -- the report -------------------------------------------------------------------------------------
def test_wilson_interval_against_newcombe_1998():
    """Newcombe, Statistics in Medicine 17 (1998) 857, table I, method 3 (score interval, no correction)."""
    for (k, n), (lo, hi) in {
        (81, 263): (0.2553, 0.3662),
        (15, 148): (0.0624, 0.1605),
        (0, 20): (0.0, 0.1611),
        (1, 29): (0.0061, 0.1718),
    }.items():
        assert wilson_interval(k, n) == pytest.approx((lo, hi), abs=5e-5)


def test_separation_finds_the_parameter_that_decides():
    rng = np.random.default_rng(1)
    x, noise = rng.uniform(0, 1, 400), rng.uniform(0, 1, 400)
    failed = x > 0.7
    strata = np.repeat(["a", "b"], 200)
    s = stratified_separation("x", x, failed, strata)
    assert s.auc == pytest.approx(1.0) and s.p_value < 0.01
    n = stratified_separation("noise", noise, failed, strata)
    assert abs(n.auc - 0.5) < 0.1 and n.p_value > 0.05
    assert separation("x", x, failed).auc == pytest.approx(1.0)


def test_report(smoke_local, capsys):
    assert cli.main(["campaign", "report", str(smoke_local)]) == 0
    text = (smoke_local / "report.md").read_text()
    rows = _rows(smoke_local)
    k = sum(r["status"] == "pass" for r in rows.values())
    lo, hi = wilson_interval(k, len(rows))
    assert f"{k} of {len(rows)} runs pass all their criteria: {k / len(rows):.1%} (95 % Wilson interval {lo:.1%} – {hi:.1%})" in text
    for r in rows.values():
        if r["status"] != "pass":
            assert f"wheelleg run {r['scenario']} --campaign {SMOKE} --sample {r['sample']}" in text
    for png in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (smoke_local / png).stat().st_size > 1000
    assert "imu_seed" in text and "success_rate.png" in text


def test_samples_override_and_scenario_dataclass_untouched():
    c = load_campaign(SMOKE)
    run = make_run(dataclasses.replace(c, samples=1), 50, "s02_balance_rest")  # beyond the file's count: still defined
    assert run.sample == 50
    assert c.scenario("s02_balance_rest").disturbances == ()


def test_ray_retries_a_task_whose_worker_died_and_records_one_that_keeps_dying(tmp_path):
    """Real worker deaths (the process exits mid-task): a task that dies once is retried and its row is the
    normal one; a task that dies every time ends, after RAY_MAX_RETRIES retries, as an error row."""
    pytest.importorskip("ray")
    from wheelleg.campaign import runner

    marks = tmp_path / "marks"
    marks.mkdir()

    def flaky(campaign, sample, scenario):
        import os as _os
        from pathlib import Path as _Path

        from wheelleg.campaign.runner import execute as _execute

        mark = _Path(marks) / f"{scenario}-{sample}"
        first = not mark.exists()
        with open(mark, "a") as f:
            f.write("attempt\n")
        if scenario == "s02_balance_rest" or first:
            _os._exit(1)  # the worker process dies
        return _execute(campaign, sample, scenario)

    c = load_campaign(SMOKE)
    todo = [(0, "s01_stand_up"), (0, "s02_balance_rest")]
    rows = {r["run_id"]: r for r in runner._ray(c, todo, 2, None, fn=flaky)}
    assert rows["s01_stand_up/0"]["status"] in ("pass", "fail")
    assert rows["s01_stand_up/0"]["criteria"] == runner.execute(c, 0, "s01_stand_up")["criteria"]
    attempts = {p.name: len(p.read_text().splitlines()) for p in marks.iterdir()}
    assert attempts == {"s01_stand_up-0": 2, "s02_balance_rest-0": 1 + runner.RAY_MAX_RETRIES}
    dead = rows["s02_balance_rest/0"]
    assert dead["status"] == "error" and dead["passed"] is False
    assert "Traceback" in dead["error"] and (
        "died" in dead["error"].lower() or "crash" in dead["error"].lower() or "exit" in dead["error"].lower()
    )
