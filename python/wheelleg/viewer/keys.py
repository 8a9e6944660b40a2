"""The keyboard of `wheelleg view`: one table (KEYMAP) from which the code acts and the help is printed.

Every key the table uses is one MuJoCo's viewer leaves alone (MUJOCO_BINDINGS,
checked by tests/cli/test_viewer_keys.py): the viewer binds every letter and
several punctuation keys to rendering flags, the digits 0–5 to geom groups,
Shift/Ctrl/Alt to its mouse perturbation, selection and menu shortcuts, and
Space, -, =, [, ], Left, Right, PgUp, Esc, Tab, Backspace and F1–F7 to its own
commands. What is left: Up, Down, Home, End, Insert, Delete, PgDn, Enter, the
digits 6–9, F8–F12 and the numeric keypad.

Keys are read as *state* (held while held, `glfw.get_key` on the viewer's
window) and as presses (the viewer's key callback, so that a tap shorter than
one loop still counts): `KeyboardInput`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import glfw
import mujoco

from wheelleg.viewer.remote_state import RemoteInput


@dataclass(frozen=True)
class Stick:
    """Holds a DT7 stick (REMOTE_STICKS name) at `value` in [-1, 1] while the key is down."""

    stick: str
    value: float


@dataclass(frozen=True)
class DbusKey:
    """Holds a DBUS keyboard bit (wheelleg.remote.KEYS name) while the key is down."""

    key: str


@dataclass(frozen=True)
class Switch:
    """Puts a DT7 switch ("switch_right"/"switch_left") to a position on the press; it stays there."""

    switch: str
    position: str


@dataclass(frozen=True)
class ViewerCommand:
    """A command of the viewer loop itself (VIEWER_COMMANDS), on the press."""

    command: str


Action = Stick | DbusKey | Switch | ViewerCommand

#: What the viewer loop does with each ViewerCommand.
VIEWER_COMMANDS = {
    "camera": "camera: track the robot / free (mouse)",
    "pause": "pause / resume the simulation",
    "step": "one DBUS frame (14 ms) while paused",
    "slower": "real-time factor ÷ 2 (down to 1/8)",
    "faster": "real-time factor × 2 (up to 2)",
    "reset": "back to the start pose, remote disarmed",
}


@dataclass(frozen=True)
class Binding:
    keys: tuple[int, ...]  # GLFW key codes
    names: str  # how the help spells them (and xdotool's names in tests/cli/test_view_xwindow.py)
    action: Action
    doc: str


#: The one key map: the code acts on it, `wheelleg view --keys` and the README print it.
KEYMAP: tuple[Binding, ...] = (
    Binding((glfw.KEY_7,), "7", Switch("switch_right", "down"), "S2 down: torque off (arms the remote)"),
    Binding((glfw.KEY_8,), "8", Switch("switch_right", "middle"), "S2 middle: torque on; from Disabled the robot stands up"),
    Binding((glfw.KEY_9,), "9", Switch("switch_right", "up"), "S2 up: torque on"),
    Binding((glfw.KEY_UP, glfw.KEY_KP_8), "Up / KP 8", Stick("right_y", 1.0), "drive forward (right stick up)"),
    Binding((glfw.KEY_DOWN, glfw.KEY_KP_2), "Down / KP 2", Stick("right_y", -1.0), "drive back (right stick down)"),
    Binding((glfw.KEY_DELETE, glfw.KEY_KP_4), "Delete / KP 4", Stick("right_x", -1.0), "turn left (right stick left)"),
    Binding((glfw.KEY_PAGE_DOWN, glfw.KEY_KP_6), "PgDn / KP 6", Stick("right_x", 1.0), "turn right (right stick right)"),
    Binding((glfw.KEY_HOME, glfw.KEY_KP_ADD), "Home / KP +", DbusKey("SHIFT"), "legs longer (DBUS key Shift)"),
    Binding((glfw.KEY_END, glfw.KEY_KP_SUBTRACT), "End / KP -", DbusKey("CTRL"), "legs shorter (DBUS key Ctrl)"),
    Binding((glfw.KEY_KP_9,), "KP 9", DbusKey("R"), "pitch trim nose up (DBUS key R)"),
    Binding((glfw.KEY_KP_3,), "KP 3", DbusKey("V"), "pitch trim nose down (DBUS key V)"),
    Binding((glfw.KEY_ENTER, glfw.KEY_KP_ENTER), "Enter / KP Enter", DbusKey("F"), "jump (DBUS key F)"),
    Binding((glfw.KEY_INSERT,), "Insert", ViewerCommand("camera"), VIEWER_COMMANDS["camera"]),
    Binding((glfw.KEY_F8,), "F8", ViewerCommand("reset"), VIEWER_COMMANDS["reset"]),
    Binding((glfw.KEY_F9,), "F9", ViewerCommand("pause"), VIEWER_COMMANDS["pause"]),
    Binding((glfw.KEY_F10,), "F10", ViewerCommand("step"), VIEWER_COMMANDS["step"]),
    Binding((glfw.KEY_F11,), "F11", ViewerCommand("slower"), VIEWER_COMMANDS["slower"]),
    Binding((glfw.KEY_F12,), "F12", ViewerCommand("faster"), VIEWER_COMMANDS["faster"]),
)


def _mujoco_bindings() -> frozenset[int]:
    """GLFW codes of the keys MuJoCo's viewer (simulate) acts on: its UI shortcuts and its own keys."""
    codes = {ord(c) for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ"}  # flags, and Ctrl/Alt + letter menu shortcuts
    codes |= {ord(c) for c in "012345"}  # geom groups (Shift: site groups)
    for table in (mujoco.mjVISSTRING, mujoco.mjRNDSTRING):  # the flags' shortcut keys, from MuJoCo itself
        codes |= {ord(row[2].upper()) for row in table if len(row[2]) == 1}
    codes |= {ord(c) for c in " -=[]"}  # pause, speed, cameras
    codes |= {
        glfw.KEY_LEFT, glfw.KEY_RIGHT, glfw.KEY_PAGE_UP, glfw.KEY_ESCAPE, glfw.KEY_TAB, glfw.KEY_BACKSPACE,
        glfw.KEY_F1, glfw.KEY_F2, glfw.KEY_F3, glfw.KEY_F4, glfw.KEY_F5, glfw.KEY_F6, glfw.KEY_F7,
        # modifiers: Ctrl+drag perturbs, Shift+drag pans, Shift+Tab, Ctrl+Q quits, Alt+letter opens sections
        glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT, glfw.KEY_LEFT_CONTROL, glfw.KEY_RIGHT_CONTROL,
        glfw.KEY_LEFT_ALT, glfw.KEY_RIGHT_ALT, glfw.KEY_LEFT_SUPER, glfw.KEY_RIGHT_SUPER,
    }  # fmt: skip
    return frozenset(codes)


#: Keys MuJoCo's viewer binds (mujoco 4.x simulate.cc, mjVISSTRING, mjRNDSTRING); KEYMAP uses none.
MUJOCO_BINDINGS = _mujoco_bindings()
#: MuJoCo's own keys worth knowing in `wheelleg view` (they stay MuJoCo's).
MUJOCO_NOTES = (
    ("Ctrl+Q / close the window", "quit (the log is written)"),
    ("Esc", "MuJoCo's free camera (Insert goes back to tracking)"),
    ("Ctrl + right drag on a body", "MuJoCo's perturbation: push the robot (double-click it first)"),
    ("Backspace", "MuJoCo's reset of the physics only: use F8"),
)


def help_text() -> str:
    """The key map as `wheelleg view --keys` prints it (the README copies it)."""
    width = max(len(b.names) for b in KEYMAP)
    lines = ["keys (viewer window focused; held keys act while held):"]
    lines += [f"  {b.names:<{width}}  {b.doc}" for b in KEYMAP]
    lines.append("MuJoCo's own:")
    width2 = max(len(k) for k, _ in MUJOCO_NOTES)
    lines += [f"  {k:<{width2}}  {v}" for k, v in MUJOCO_NOTES]
    lines.append("arming: S2 must be seen down before middle/up enables: press 7, then 8.")
    return "\n".join(lines)


_BY_CODE: dict[int, Binding] = {code: b for b in KEYMAP for code in b.keys}


def remote_input(held: Iterable[int], pressed: Iterable[int]) -> tuple[RemoteInput, list[str]]:
    """The remote input of the keys `held` now and `pressed` (in order) since the last call; the ViewerCommands pressed."""
    sticks: dict[str, float] = {}
    keys: set[str] = set()
    switches: list[tuple[str, str]] = []
    commands: list[str] = []
    for code in held:
        action = _BY_CODE[code].action if code in _BY_CODE else None
        if isinstance(action, Stick):
            sticks[action.stick] = max(-1.0, min(1.0, sticks.get(action.stick, 0.0) + action.value))
        elif isinstance(action, DbusKey):
            keys.add(action.key)
    for code in pressed:
        action = _BY_CODE[code].action if code in _BY_CODE else None
        if isinstance(action, Switch):
            switches.append((action.switch, action.position))
        elif isinstance(action, ViewerCommand):
            commands.append(action.command)
    return RemoteInput(sticks=sticks, keys=frozenset(keys), switches=tuple(switches)), commands


class KeyboardInput:
    """Key state of the viewer's window, plus the presses its key callback reported.

    `on_key` is the `launch_passive` key callback (it runs on the viewer's thread,
    where the window's GL context is current: that is how the window is found).
    `poll` must be called with the viewer's lock held and the viewer running,
    so the window cannot be destroyed under it.
    """

    def __init__(self, get_key: Callable[[Any, int], int] = glfw.get_key) -> None:
        self._get_key = get_key
        self._window: object | None = None
        self._taps: list[int] = []
        self._lock = threading.Lock()
        self._down: set[int] = set()

    def on_key(self, keycode: int) -> None:
        if self._window is None:
            self._window = glfw.get_current_context()
        with self._lock:
            self._taps.append(keycode)

    def poll(self) -> tuple[set[int], list[int]]:
        """(held, pressed): the KEYMAP keys down now (or tapped since the last poll), and those newly
        pressed, in the order they were pressed."""
        with self._lock:
            taps, self._taps = [k for k in dict.fromkeys(self._taps) if k in _BY_CODE], []
        down = set()
        if self._window is not None:
            down = {code for code in _BY_CODE if self._get_key(self._window, code) == glfw.PRESS}
        # a press is new when the key was up at the last poll (auto-repeat of a held key is not)
        pressed = [k for k in taps if k not in self._down]
        pressed += sorted(down - self._down - set(pressed))
        self._down = down
        return down | set(taps), pressed
