"""`wheelleg view` in a real X window (Xvfb), driven with real key events (xdotool).

The whole program runs as a user starts it; the test only sends keys and reads
the log the program writes when it quits. A hang fails on the timeout instead
of hanging CI. In CI (CI set) a missing Xvfb or xdotool fails: scripts/setup.sh
installs them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import wheelleg
from wheelleg.sim import Log
from wheelleg.sim.metrics import MODE_CODES
from wheelleg.viewer import keys

pytestmark = [
    pytest.mark.xwindow,
    pytest.mark.skipif(not hasattr(wheelleg, "Controller"), reason="wheelleg.Controller not built"),
]

#: Wall-clock limits, s: the window must appear within STARTUP_S, the program end within EXIT_S of Quit.
STARTUP_S = 90.0
EXIT_S = 60.0


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        msg = f"{tool} is not installed (scripts/setup.sh installs it)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture
def display():
    """A fresh Xvfb server on a free display number (Xvfb picks it: -displayfd); killed afterwards."""
    xvfb = _need("Xvfb")
    _need("xdotool")
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [xvfb, "-displayfd", str(write_fd), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
        pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    os.close(write_fd)
    try:
        with os.fdopen(read_fd) as f:
            number = f.readline().strip()
        if not number:
            pytest.fail(f"Xvfb did not start (exit code {proc.poll()})")
        yield f":{number}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


class Xdo:
    """xdotool on one display and window."""

    def __init__(self, display: str):
        self.env = {**os.environ, "DISPLAY": display}
        self.window = ""

    def __call__(self, *args: str) -> str:
        out = subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True, timeout=30)
        return out.stdout.strip()

    def wait_window(self, proc: subprocess.Popen, timeout_s: float) -> None:
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            if proc.poll() is not None:
                pytest.fail(f"wheelleg view exited with {proc.returncode} before its window appeared:\n{_output(proc)}")
            found = self("search", "--name", "MuJoCo")
            if found:
                self.window = found.split()[0]
                self("windowfocus", "--sync", self.window)
                return
            time.sleep(0.5)
        proc.kill()
        pytest.fail(f"no MuJoCo window after {timeout_s:.0f} s:\n{_output(proc)}")

    def hold(self, key: str, seconds: float) -> None:
        self("keydown", key)
        time.sleep(seconds)
        self("keyup", key)

    def tap(self, key: str) -> None:
        self("key", key)


def _output(proc: subprocess.Popen) -> str:
    try:
        out, _ = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def _xdotool_name(doc: str) -> str:
    """The X key name of the KEYMAP binding with this doc (the test drives the table the code uses)."""
    names = {"Up": "Up", "Down": "Down", "Delete": "Delete", "Enter": "Return", "7": "7", "8": "8", "F9": "F9"}
    (binding,) = [b for b in keys.KEYMAP if b.doc.startswith(doc)]
    return names[binding.names.split(" / ")[0]]


def test_view_in_a_real_window_arms_stands_drives_turns_jumps_and_quits(display, tmp_path: Path):
    log_path = tmp_path / "view.npz"
    env = {**os.environ, "DISPLAY": display, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "wheelleg", "view", "--log", str(log_path)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    xdo = Xdo(display)
    try:
        xdo.wait_window(proc, STARTUP_S)
        time.sleep(1.0)
        xdo.tap(_xdotool_name("S2 down"))  # arm
        time.sleep(0.5)
        xdo.tap(_xdotool_name("S2 middle"))  # torque on: stand up
        time.sleep(6.0)
        xdo.hold(_xdotool_name("drive forward"), 3.0)
        time.sleep(1.0)
        xdo.hold(_xdotool_name("turn left"), 2.0)
        time.sleep(2.0)
        xdo.tap(_xdotool_name("jump"))
        time.sleep(4.0)
        xdo("key", "ctrl+q")  # MuJoCo's Quit
        try:
            rc = proc.wait(timeout=EXIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"wheelleg view did not end within {EXIT_S:.0f} s of Quit (hung):\n{_output(proc)}")
    finally:
        if proc.poll() is None:
            proc.kill()
    out = _output(proc)
    print(out)
    assert rc == 0, out
    assert log_path.exists(), out

    log = Log.load(log_path)
    t = log.time_s
    enable = log.command("enable") > 0.5
    mode = np.round(log.telemetry("mode")).astype(int)
    assert enable.any(), "never armed and enabled"
    t_on = t[enable][0]
    balance = mode == MODE_CODES["Balance"]
    assert balance.any(), f"never stood up (modes seen: {sorted(set(mode.tolist()))})"
    t_up = t[balance][0]
    assert t_up > t_on
    # it stayed up: balancing from then on, never Fallen
    assert not (mode[t >= t_up] == MODE_CODES["Fallen"]).any()
    assert mode[-1] == MODE_CODES["Balance"]

    # drove forward: the remote's full forward speed was commanded and the base moved forward
    speed_cmd = log.command("speed_m_s")
    assert speed_cmd.max() > 1.0
    driving = speed_cmd > 0.5
    fwd = log["truth_forward_vel_m_s"]
    assert fwd[driving].max() > 0.5
    xy = log["truth_pos_m"][:, :2]
    assert np.linalg.norm(xy[driving][-1] - xy[t >= t_up][0]) > 0.5

    # turned left: a positive yaw rate was commanded and the heading changed by more than 0.5 rad
    yaw_cmd = log.command("yaw_rate_rad_s")
    assert yaw_cmd.max() > 1.0 and yaw_cmd.min() > -0.1
    yaw = np.unwrap(log["truth_yaw_rad"])
    turning = yaw_cmd > 0.5
    assert yaw[turning][-1] - yaw[turning][0] > 0.5

    # jumped: the command fired, both wheels left the ground (MuJoCo's contact force), it landed balancing
    assert log.command("jump").any()
    t_jump = t[log.command("jump") > 0.5][0]
    airborne = (log["truth_normal_force_n"] < 1e-6).all(axis=1) & (t > t_jump)
    assert airborne.any(), "both wheels never left the ground after the jump command"
    assert mode[-1] == MODE_CODES["Balance"]
