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
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from wheelleg.sim import Log
from wheelleg.sim.metrics import MODE_CODES
from wheelleg.viewer import keys
from wheelleg.viewer.window import RUNNING

pytestmark = [
    pytest.mark.xwindow,
    # One CI run in about ten saw the viewer process abort in glibc ("malloc(): unsorted double
    # linked list corrupted", SIGABRT) in the DR16 test; it did not recur in 8 repeats, with or
    # without load. A class of MuJoCo passive-viewer crashes at window teardown is known upstream.
    # One rerun (pytest-rerunfailures, shown as R in the report); a second failure fails the test.
    pytest.mark.flaky(reruns=1),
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

    def wait_window(self, proc: View, timeout_s: float) -> None:
        """Until the program's loop runs (its RUNNING line), then focus its window."""
        proc.wait_for(RUNNING, timeout_s)
        found = self("search", "--name", "MuJoCo")
        if not found:
            proc.kill()
            pytest.fail(f"the loop runs but there is no MuJoCo window:\n{proc.output()}")
        self.window = found.split()[0]
        self("windowfocus", "--sync", self.window)

    def hold(self, key: str, seconds: float) -> None:
        self("keydown", key)
        time.sleep(seconds)
        self("keyup", key)

    def tap(self, key: str) -> None:
        self("key", key)


class View:
    """`wheelleg view ARGS` on a display, its output collected as it comes."""

    def __init__(self, display: str, *args: str):
        env = {**os.environ, "DISPLAY": display, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "wheelleg", "view", *args],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    def output(self) -> str:
        self._reader.join(timeout=5)
        if not self._reader.is_alive() and self.proc.stdout is not None:
            self.proc.stdout.close()
        return "".join(self.lines)

    def wait_for(self, text: str, timeout_s: float) -> None:
        t_end = time.monotonic() + timeout_s
        while not any(text in line for line in self.lines):
            if self.proc.poll() is not None:
                pytest.fail(f"wheelleg view exited with {self.proc.returncode} before {text!r}:\n{self.output()}")
            if time.monotonic() > t_end:
                self.kill()
                pytest.fail(f"no {text!r} from wheelleg view after {timeout_s:.0f} s:\n{self.output()}")
            time.sleep(0.2)

    def wait(self, timeout_s: float, after: str) -> int:
        """The exit code; fails (and kills) when the program is still running timeout_s after `after`."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"wheelleg view did not end within {timeout_s:.0f} s of {after} (hung):\n{self.output()}")

    def kill(self) -> None:
        """Make sure it has ended (and its output pipe is closed)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.output()


def _xdotool_name(doc: str) -> str:
    """The X key name of the KEYMAP binding with this doc (the test drives the table the code uses)."""
    names = {"Up": "Up", "Down": "Down", "Delete": "Delete", "Enter": "Return", "7": "7", "8": "8", "F9": "F9"}
    (binding,) = [b for b in keys.KEYMAP if b.doc.startswith(doc)]
    return names[binding.names.split(" / ")[0]]


def _quit(xdo: Xdo, view: View) -> int:
    xdo("key", "ctrl+q")  # MuJoCo's Quit
    return view.wait(EXIT_S, "Quit")


#: How old the drawn frame's data may be, s (software GL on a busy machine draws ~1 frame/s).
CAMERA_LAG_S = 2.5


def _camera_miss_m(log: Log) -> float:
    """Largest distance from the viewer camera's look-at point to the robot's path in the CAMERA_LAG_S before, m."""
    t, xy, lookat = log.time_s, log["truth_pos_m"][:, :2], log["viewer_camera_lookat_m"][:, :2]
    lag = round(CAMERA_LAG_S / float(np.median(np.diff(t))))
    miss = 0.0
    for i in range(0, len(t), 25):
        path = xy[max(0, i - lag) : i + 1]
        miss = max(miss, float(np.linalg.norm(path - lookat[i], axis=1).min()))
    return miss


def test_view_in_a_real_window_arms_stands_drives_turns_jumps_and_quits(display, tmp_path: Path):
    log_path = tmp_path / "view.npz"
    view = View(display, "--log", str(log_path))
    xdo = Xdo(display)
    try:
        xdo.wait_window(view, STARTUP_S)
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
        rc = _quit(xdo, view)
    finally:
        view.kill()
    out = view.output()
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

    # the camera followed: it looked at where the robot was (a free camera would stay behind). The
    # look-at point is the one of the last frame drawn, from data up to a frame old: compare it with
    # the robot's path over the preceding CAMERA_LAG_S, not with its pose at the same instant
    assert np.linalg.norm(xy[-1] - xy[t >= t_up][0]) > 2.0
    assert _camera_miss_m(log) < 0.3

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
    view = View(display, "--remote-serial", os.ttyname(slave), "--log", str(log_path))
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
        xdo.wait_window(view, STARTUP_S)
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
        rc = _quit(xdo, view)
    finally:
        stop.set()
        view.kill()
        os.close(master)
        os.close(slave)
    assert rc == 0, view.output()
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
    view = View(display, "--log", str(log_path))
    xdo = Xdo(display)
    try:
        xdo.wait_window(view, STARTUP_S)
        time.sleep(1.0)
        view.proc.send_signal(signal.SIGINT)
        rc = view.wait(EXIT_S, "Ctrl-C")
    finally:
        view.kill()
    out = view.output()
    assert rc == 0, out
    assert "interrupted" in out and len(Log.load(log_path)) > 0


def _close_window(display: str, window: str) -> None:
    """What a window manager's close button does: a WM_DELETE_WINDOW client message (Xlib via ctypes)."""
    import ctypes

    class XClientMessageEvent(ctypes.Structure):
        _fields_ = [
            ("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int), ("display", ctypes.c_void_p),
            ("window", ctypes.c_ulong), ("message_type", ctypes.c_ulong), ("format", ctypes.c_int), ("data", ctypes.c_long * 5),
        ]  # fmt: skip

    class XEvent(ctypes.Union):
        _fields_ = [("xclient", XClientMessageEvent), ("pad", ctypes.c_long * 24)]

    x11 = ctypes.CDLL("libX11.so.6")
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XInternAtom.restype = ctypes.c_ulong
    x11.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    x11.XSendEvent.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_long, ctypes.POINTER(XEvent)]
    x11.XFlush.argtypes = x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    dpy = x11.XOpenDisplay(display.encode())
    assert dpy, f"cannot open display {display}"
    ev = XEvent()
    ev.xclient.type = 33  # ClientMessage
    ev.xclient.window = int(window)
    ev.xclient.message_type = x11.XInternAtom(dpy, b"WM_PROTOCOLS", 0)
    ev.xclient.format = 32
    ev.xclient.data[0] = x11.XInternAtom(dpy, b"WM_DELETE_WINDOW", 0)
    x11.XSendEvent(dpy, int(window), 0, 0, ctypes.byref(ev))
    x11.XFlush(dpy)
    x11.XCloseDisplay(dpy)


def test_view_ends_cleanly_when_the_window_is_closed(display, tmp_path: Path):
    log_path = tmp_path / "closed.npz"
    view = View(display, "--log", str(log_path))
    xdo = Xdo(display)
    try:
        xdo.wait_window(view, STARTUP_S)
        time.sleep(1.0)
        _close_window(display, xdo.window)
        rc = view.wait(EXIT_S, "closing its window")
    finally:
        view.kill()
    out = view.output()
    assert rc == 0, out
    assert len(Log.load(log_path)) > 0 and "written to" in out
