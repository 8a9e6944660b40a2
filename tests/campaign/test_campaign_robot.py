"""A campaign on a robot folder (`wheelleg campaign FILE --robot DIR`, i.e. $WHEELLEG_ROBOT): its
random commands are checked against, and drawn within, that robot's remote ranges (its gain table's
leg range), not the compiled-in reference robot's."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import wheelleg
from wheelleg import model as wm
from wheelleg import robot_dir
from wheelleg.campaign import CampaignError, load_campaign, make_run
from wheelleg.campaign.spec import remote_ranges

#: A leg range inside the reference robot's [L0_MIN_M, L0_MAX_M] at neither end (m).
OWN_L0_M = (0.13, 0.22)
CAMPAIGN = (
    'description = "x"\nscenarios = ["s02_balance_rest"]\nsamples = 2\nseed = 1\n'
    '[commands]\nscenarios = ["s02_balance_rest"]\ninterval_s = [0.5, 1.0]\nleg_length_m = [{lo}, {hi}]\n'
)


@pytest.fixture
def robot_folder(tmp_path: Path) -> Path:
    """A robot folder whose data file is the compiled-in robot's with another leg range (what
    `wheelleg robot build` writes, without the minutes of the design pipeline)."""
    path = tmp_path / "robot"
    path.mkdir()
    for name in (robot_dir.PARAMS_FILE, wm.ROBOT_MODEL):
        shutil.copyfile(wm.models_dir() / name, path / name)
    gains = {
        "l0_min_m": OWN_L0_M[0],
        "l0_max_m": OWN_L0_M[1],
        "period_s": wheelleg.GAIN_PERIOD_S,
        "coeffs": wheelleg.GAIN_COEFFS.tolist(),
        "history_coeffs": wheelleg.GAIN_HISTORY_COEFFS.tolist(),
    }
    robot = dict(wheelleg.ROBOT, standing_l0_m=0.17)
    (path / robot_dir.DATA_FILE).write_text(json.dumps({"gains": gains, "robot": robot}))
    return path


def _campaign(tmp_path: Path, lo: float, hi: float) -> Path:
    f = tmp_path / "legs.toml"
    f.write_text(CAMPAIGN.format(lo=lo, hi=hi))
    return f


def test_remote_ranges_are_the_robot_folders(robot_folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ref = remote_ranges()["leg_length_m"]
    assert ref == pytest.approx((wheelleg.L0_MIN_M, wheelleg.L0_MAX_M))
    assert remote_ranges(robot_folder)["leg_length_m"] == pytest.approx(OWN_L0_M)
    monkeypatch.setenv(robot_dir.ENV, str(robot_folder))  # what `--robot DIR` does
    assert remote_ranges()["leg_length_m"] == pytest.approx(OWN_L0_M)
    monkeypatch.delenv(robot_dir.ENV)
    assert remote_ranges()["leg_length_m"] == pytest.approx(ref)


def test_a_campaign_with_robot_checks_and_draws_within_its_leg_range(
    robot_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    top = _campaign(tmp_path, OWN_L0_M[1] - 0.02, remote_ranges()["leg_length_m"][1])  # fine on the reference robot
    load_campaign(top)
    monkeypatch.setenv(robot_dir.ENV, str(robot_folder))
    with pytest.raises(CampaignError, match=r"commands.leg_length_m: must lie within the remote's range \[0.13, 0.22\]"):
        load_campaign(top)
    inside = load_campaign(_campaign(tmp_path, *OWN_L0_M))
    legs = [c.fields["leg_length_m"] for k in range(2) for c in make_run(inside, k, "s02_balance_rest").commands]
    assert legs and all(OWN_L0_M[0] <= v <= OWN_L0_M[1] for v in legs)
