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
        out = subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True, timeout=30, check=False)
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


def _start_view(display: str, *args: str) -> subprocess.Popen:
    env = {**os.environ, "DISPLAY": display, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "wheelleg", "view", *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def _quit(xdo: Xdo, proc: subprocess.Popen) -> str:
    xdo("key", "ctrl+q")
    try:
        proc.wait(timeout=EXIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"wheelleg view did not end within {EXIT_S:.0f} s of Quit (hung):\n{_output(proc)}")
    return _output(proc)


def test_view_in_a_real_window_arms_stands_drives_turns_jumps_and_quits(display, tmp_path: Path):
    log_path = tmp_path / "view.npz"
    proc = _start_view(display, "--log", str(log_path))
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
        out = _quit(xdo, proc)  # MuJoCo's Quit (Ctrl+Q)
    finally:
        if proc.poll() is None:
            proc.kill()
    print(out)
    assert proc.returncode == 0, out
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

    # the camera followed: it looked at the robot wherever it drove (a free camera would stay behind)
    lookat_xy = log["viewer_camera_lookat_m"][:, :2]
    after_up = t >= t_up
    assert np.linalg.norm(xy[-1] - xy[after_up][0]) > 1.0
    assert np.linalg.norm(lookat_xy[after_up] - xy[after_up], axis=1).max() < 0.3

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


def test_view_with_a_dr16_on_a_serial_line(display, tmp_path: Path):
    """`--remote-serial` on a pty: the test is the DR16, writing DBUS frames at its 14 ms pace."""
    import threading

    from wheelleg.remote import NEUTRAL, encode_dbus

    master, slave = os.openpty()
    log_path = tmp_path / "serial.npz"
    proc = _start_view(display, "--remote-serial", os.ttyname(slave), "--log", str(log_path))
    xdo = Xdo(display)
    stop = threading.Event()

    def dr16(script):
        for state, seconds in script:
            frame = encode_dbus(dict(NEUTRAL, **state))
            for _ in range(round(seconds / 0.014)):
                if stop.is_set():
                    return
                os.write(master, frame)
                time.sleep(0.014)

    try:
        xdo.wait_window(proc, STARTUP_S)
        script = [
            ({}, 0.5),
            ({"switch_right": "middle"}, 5.0),
            ({"switch_right": "middle", "right_y": 1.0}, 2.0),
            ({"switch_right": "middle"}, 1.0),
        ]
        writer = threading.Thread(target=dr16, args=(script,), daemon=True)
        writer.start()
        writer.join(timeout=30)
        time.sleep(3.5)  # the receiver goes silent: the mapper brakes, holds, then releases after 2 s
        out = _quit(xdo, proc)
    finally:
        stop.set()
        if proc.poll() is None:
            proc.kill()
        os.close(master)
        os.close(slave)
    assert proc.returncode == 0, out
    log = Log.load(log_path)
    mode = np.round(log.telemetry("mode")).astype(int)
    link = log["remote_link"]
    enable = log.command("enable") > 0.5
    assert enable.any() and (mode == MODE_CODES["Balance"]).any()
    assert log.command("speed_m_s").max() > 1.0 and log["truth_forward_vel_m_s"].max() > 0.5
    fed = np.flatnonzero(link == 0.0)
    assert len(fed) and (link[fed[-1] :] > 0.0).any(), "the receiver going silent never showed"
    assert link[-1] == 2.0 and not enable[-1]  # released after the timeout: disabled, as on the robot


def test_view_ends_cleanly_on_ctrl_c(display, tmp_path: Path):
    import signal

    log_path = tmp_path / "interrupted.npz"
    proc = _start_view(display, "--log", str(log_path))
    xdo = Xdo(display)
    try:
        xdo.wait_window(proc, STARTUP_S)
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=EXIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"wheelleg view did not end within {EXIT_S:.0f} s of Ctrl-C:\n{_output(proc)}")
    finally:
        if proc.poll() is None:
            proc.kill()
    out = _output(proc)
    assert proc.returncode == 0, out
    assert "interrupted" in out and len(Log.load(log_path)) > 0
