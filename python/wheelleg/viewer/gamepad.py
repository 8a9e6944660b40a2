"""A USB gamepad as the DT7: SDL's game-controller API through pygame (extra [view]).

SDL maps any pad in its database (Xbox, PlayStation, Switch Pro, most generic
ones) onto one layout, so GAMEPAD_MAP names SDL's axes and buttons, not a
device's raw indices. The sticks are the DT7's sticks; face buttons set the
right switch S2, the D-pad the left switch S1, X jumps.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from wheelleg.viewer.remote_state import RemoteInput

#: Stick travel treated as centred (pads rest a few % off centre; the mapper removes 5 % more).
DEADBAND = 0.08
_AXIS_FULL = 32767.0


@dataclass(frozen=True)
class PadAxis:
    axis: str  # pygame CONTROLLER_AXIS_<axis>
    stick: str  # DT7 stick
    sign: float  # SDL's y axes point down, the DT7's up


@dataclass(frozen=True)
class PadButton:
    button: str  # pygame CONTROLLER_BUTTON_<button>
    label: str  # as the help prints it
    doc: str
    switch: tuple[str, str] | None = None  # (switch, position) on the press
    key: str | None = None  # DBUS key held while down


#: The one gamepad map (the help and the README print it).
GAMEPAD_AXES = (
    PadAxis("RIGHTY", "right_y", -1.0),
    PadAxis("RIGHTX", "right_x", 1.0),
    PadAxis("LEFTY", "left_y", -1.0),
    PadAxis("LEFTX", "left_x", 1.0),
)
GAMEPAD_BUTTONS = (
    PadButton("B", "B", "S2 down: torque off (arms)", switch=("switch_right", "down")),
    PadButton("A", "A", "S2 middle: torque on / stand up", switch=("switch_right", "middle")),
    PadButton("Y", "Y", "S2 up", switch=("switch_right", "up")),
    PadButton("DPAD_DOWN", "D-pad down", "S1 down: left stick = leg height", switch=("switch_left", "down")),
    PadButton("DPAD_LEFT", "D-pad left", "S1 middle: left stick = pitch / roll", switch=("switch_left", "middle")),
    PadButton("DPAD_RIGHT", "D-pad right", "S1 middle", switch=("switch_left", "middle")),
    PadButton("DPAD_UP", "D-pad up", "S1 up (middle → up jumps)", switch=("switch_left", "up")),
    PadButton("X", "X", "jump (DBUS key F)", key="F"),
    PadButton("LEFTSHOULDER", "LB", "pitch trim nose up (R)", key="R"),
    PadButton("RIGHTSHOULDER", "RB", "pitch trim nose down (V)", key="V"),
)


def help_text() -> str:
    lines = ["gamepad (--gamepad; SDL layout, Xbox names):", "  right stick  drive (up/down) and turn (left/right)"]
    lines.append("  left stick   leg height (S1 down/up) or pitch and roll (S1 middle)")
    lines += [f"  {b.label:<12} {b.doc}" for b in GAMEPAD_BUTTONS]
    return "\n".join(lines)


def _deadband(v: float) -> float:
    if abs(v) <= DEADBAND:
        return 0.0
    return max(-1.0, min(1.0, (abs(v) - DEADBAND) / (1.0 - DEADBAND) * (1.0 if v > 0 else -1.0)))


class Gamepad:
    """The first game controller SDL sees (opened when it appears, dropped when unplugged)."""

    def __init__(self) -> None:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        # no pygame window: SDL's dummy video driver keeps its event pump off the X server GLFW uses
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
        try:
            import pygame
            from pygame._sdl2 import controller
        except ImportError as e:
            raise ImportError(f"--gamepad needs pygame ({e}): pip install 'wheelleg[view]'") from None
        self._pg, self._ctl = pygame, controller
        pygame.display.init()  # the event pump needs it
        pygame.joystick.init()
        controller.init()
        self._pad: Any = None
        self._down: set[str] = set()
        self.name = ""

    def _open(self) -> None:
        ctl = self._ctl
        for i in range(ctl.get_count()):
            if ctl.is_controller(i):
                self._pad = ctl.Controller(i)
                self.name = self._pad.name
                return

    def read(self) -> RemoteInput:
        """This instant's sticks, held keys and switch presses (nothing while no pad is connected)."""
        pg = self._pg
        pg.event.pump()
        pg.event.clear()  # state is read below; keep SDL's queue empty
        if self._pad is not None and not self._pad.attached():
            self._pad, self.name, self._down = None, "", set()
        if self._pad is None:
            self._open()
            if self._pad is None:
                return RemoteInput()
        pad = self._pad
        sticks = {a.stick: a.sign * _deadband(pad.get_axis(getattr(pg, f"CONTROLLER_AXIS_{a.axis}")) / _AXIS_FULL) for a in GAMEPAD_AXES}
        down = {b.button for b in GAMEPAD_BUTTONS if pad.get_button(getattr(pg, f"CONTROLLER_BUTTON_{b.button}"))}
        switches = tuple(b.switch for b in GAMEPAD_BUTTONS if b.switch and b.button in down - self._down)
        keys = frozenset(b.key for b in GAMEPAD_BUTTONS if b.key and b.button in down)
        self._down = down
        return RemoteInput(sticks=sticks, keys=keys, switches=switches)

    def close(self) -> None:
        if self._pad is not None:
            self._pad.quit()
            self._pad = None
        self._ctl.quit()
        self._pg.joystick.quit()
        self._pg.display.quit()
