"""Keyboard teleop through the emulated remote: viewer keys → DBUS RemoteState → bytes → RemoteMapper → Command.

The path is the firmware's: a remote state is encoded to an 18-byte DBUS
frame every 14 ms (the DR16's period), the mapper turns the frame into a
Command, and the controller runs on it at the control rate.

MuJoCo's viewer reports key presses (and the keyboard's auto-repeat), not
releases, so a press holds its DBUS key bit for KEY_HOLD_S; holding the key
down keeps it held through auto-repeat. The viewer binds most letters and the
digits 0–5 to its own toggles, so the remote's keyboard bits come from keys it
leaves free (VIEWER_KEYS, and `wheelleg view --help`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wheelleg.remote import KEYS, NEUTRAL, RemoteMapper, encode_dbus
from wheelleg.sim import Log, Simulation

#: DR16 receiver frame period, s.
DBUS_PERIOD_S = 0.014
#: How long one key press holds its DBUS key bit, s (longer than the keyboard's auto-repeat delay).
KEY_HOLD_S = 0.6

# GLFW key codes (glfw3.h)
_UP, _DOWN, _LEFT, _RIGHT = 265, 264, 263, 262
_PAGE_UP, _PAGE_DOWN, _HOME, _END, _ENTER = 266, 267, 268, 269, 257
_LEFT_SHIFT, _LEFT_CTRL, _RIGHT_SHIFT, _RIGHT_CTRL = 340, 341, 344, 345

#: Viewer key code → ("key", DBUS key name) or ("switch_right", position).
VIEWER_KEYS: dict[int, tuple[str, str]] = {
    _UP: ("key", "W"),
    _DOWN: ("key", "S"),
    _LEFT: ("key", "A"),
    _RIGHT: ("key", "D"),
    _PAGE_UP: ("key", "SHIFT"),
    _LEFT_SHIFT: ("key", "SHIFT"),
    _RIGHT_SHIFT: ("key", "SHIFT"),
    _PAGE_DOWN: ("key", "CTRL"),
    _LEFT_CTRL: ("key", "CTRL"),
    _RIGHT_CTRL: ("key", "CTRL"),
    _HOME: ("key", "R"),
    _END: ("key", "V"),
    _ENTER: ("key", "F"),
    ord("7"): ("switch_right", "down"),
    ord("8"): ("switch_right", "middle"),
    ord("9"): ("switch_right", "up"),
}
HELP = """keys (viewer window focused):
  7 / 8 / 9        right switch S2 down (disarm, torque off) / middle / up (torque on; from Disabled: stand up)
                   the mapper arms only after S2 was seen down: press 7, then 8
  Up / Down        drive forward / back (DBUS keys W / S, 1.5 m/s)
  Left / Right     turn left / right (A / D, 3 rad/s)
  PgUp / PgDn      longer / shorter legs (Shift / Ctrl, 0.2 m/s), also Shift / Ctrl
  Home / End       pitch trim nose up / down (R / V, 0.5 rad/s)
  Enter            jump (F)
a press holds its key for 0.6 s; hold the key down to keep it held."""


class KeyboardRemote:
    """The remote's state from key presses: switches stay where they were put, key bits expire after KEY_HOLD_S."""

    def __init__(self, hold_s: float = KEY_HOLD_S) -> None:
        self.hold_s = hold_s
        self.switch_right = "down"
        self.switch_left = "down"  # left stick job: leg height (the sticks are not emulated)
        self._until: dict[str, float] = {}

    def press(self, keycode: int, now_s: float) -> bool:
        """A viewer key press at time now_s (s); False for keys the remote does not use."""
        action = VIEWER_KEYS.get(keycode)
        if action is None:
            return False
        kind, value = action
        if kind == "switch_right":
            self.switch_right = value
        else:
            self._until[value] = now_s + self.hold_s
        return True

    def keys(self, now_s: float) -> int:
        """DBUS key bit-field of the keys held at now_s."""
        bits = 0
        for name, until in list(self._until.items()):  # the viewer thread may add keys meanwhile
            if now_s < until:
                bits |= KEYS[name]
        return bits

    def state(self, now_s: float) -> dict:
        """The remote state at now_s, as `encode_dbus` takes it."""
        return dict(NEUTRAL, switch_right=self.switch_right, switch_left=self.switch_left, keys=self.keys(now_s))


@dataclass(frozen=True)
class Status:
    """What the overlay shows: mode, leg lengths (m) and support force estimates (N), last row of a frame."""

    time_s: float
    mode: str
    l0_m: tuple[float, float]
    support_n: tuple[float, float]
    speed_cmd_m_s: float
    enable: bool

    def text(self) -> tuple[str, str]:
        names = "time\nmode\nenable\nspeed cmd\nL0 left / right\nF_N left / right"
        values = (
            f"{self.time_s:.2f} s\n{self.mode}\n{self.enable}\n{self.speed_cmd_m_s:+.2f} m/s\n"
            f"{self.l0_m[0]:.3f} / {self.l0_m[1]:.3f} m\n{self.support_n[0]:.1f} / {self.support_n[1]:.1f} N"
        )
        return names, values


class Teleop:
    """The closed loop driven by a KeyboardRemote: one DBUS frame, mapper update and command per DBUS_PERIOD_S."""

    def __init__(self, scene: str | Path = "scene.xml", keyframe: str = "standing", seed: int = 0, noise: bool = True):
        self.sim = Simulation(scene, seed=seed, noise=noise)
        self.sim.reset(keyframe)
        self.remote = KeyboardRemote()
        self.mapper = RemoteMapper()
        # whole control periods per DBUS frame (7 at 500 Hz)
        self.frame_periods = max(1, round(DBUS_PERIOD_S / self.sim.period_s))
        self.frame_s = self.frame_periods * self.sim.period_s
        self.command: Any = None  # the last wheelleg.Command of the mapper
        self.last: Status | None = None

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    def press(self, keycode: int) -> bool:
        """A key press now (simulated time)."""
        return self.remote.press(keycode, self.sim.time_s)

    def frame(self) -> Log:
        """One DBUS frame: state → bytes → mapper → Command → the controller for frame_s; the Log of it."""
        frame = encode_dbus(self.remote.state(self.sim.time_s))
        cmd = self.mapper.update(frame, self.frame_s)
        self.command = cmd
        self.sim.set_command(
            enable=cmd.enable, speed_m_s=cmd.speed_m_s, yaw_rate_rad_s=cmd.yaw_rate_rad_s,
            leg_length_m=cmd.leg_length_m, pitch_rad=cmd.pitch_rad, roll_rad=cmd.roll_rad,
            turn_compensation=cmd.turn_compensation, jump=cmd.jump,
        )  # fmt: skip
        log = self.sim.run(self.frame_s)
        self.last = Status(
            float(log.time_s[-1]),
            str(getattr(self.sim.controller, "mode", "?")),
            (float(log.telemetry("l0_m_l")[-1]), float(log.telemetry("l0_m_r")[-1])),
            (float(log.telemetry("support_n_l")[-1]), float(log.telemetry("support_n_r")[-1])),
            float(cmd.speed_m_s),
            bool(cmd.enable),
        )
        return log

    def run(self, duration_s: float, events: dict[float, list[int]] | None = None) -> Log:
        """Scripted teleop: `events` maps times (s, simulated) to key codes pressed then; the Log of the run."""
        pending = sorted((events or {}).items())
        logs = []
        end = self.sim.time_s + duration_s - 1e-9
        while self.sim.time_s < end:
            while pending and pending[0][0] <= self.sim.time_s + 1e-9:
                for key in pending.pop(0)[1]:
                    self.press(key)
            logs.append(self.frame())
        return Log.concat(logs)


def view(scene: str | Path = "scene.xml", keyframe: str = "standing", seed: int = 0, noise: bool = True) -> int:
    """The MuJoCo viewer on a Teleop loop, paced to real time, with a text overlay; returns when the window closes."""
    import mujoco
    import mujoco.viewer

    tele = Teleop(scene, keyframe, seed, noise)
    print(HELP)
    with mujoco.viewer.launch_passive(tele.sim.model, tele.sim.data, key_callback=tele.press) as v:
        wall0, sim0 = time.perf_counter(), tele.time_s
        while v.is_running():
            with v.lock():
                tele.frame()
                if tele.last is not None:
                    left, right = tele.last.text()
                    v.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right))
            v.sync()
            ahead = (tele.time_s - sim0) - (time.perf_counter() - wall0)
            if ahead > 0:
                time.sleep(ahead)
    return 0
