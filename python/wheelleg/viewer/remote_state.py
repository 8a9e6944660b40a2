"""The DT7 remote as the viewer's inputs move it: sticks, switches, DBUS keyboard bits.

Each source (keyboard, gamepad) gives a `RemoteInput` per loop; `RemoteState`
adds them up the way one remote would show them: sticks summed and clipped to
[-1, 1], keys or-ed, a switch staying where the last source put it. Switch
moves take effect one per DBUS frame (`move_switches`): 7 then 8 pressed within
one loop still show S2 down to the mapper before middle, as a hand would. A real
receiver on a serial line gives whole DBUS states instead (`set_dbus`).
The result goes to `Simulation.set_remote`, which encodes it as the DR16's
frame every 14 ms for the core's RemoteMapper.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from wheelleg.remote import KEYS
from wheelleg.sim.simulation import REMOTE_KEYS

STICKS = ("right_x", "right_y", "left_x", "left_y")
SWITCHES = ("switch_right", "switch_left")


@dataclass(frozen=True)
class RemoteInput:
    """What one input source asks of the remote now: stick deflections in [-1, 1] (absent: centred),
    DBUS keys held, and switch moves (switch, position) in the order they were made."""

    sticks: Mapping[str, float] = field(default_factory=dict)
    keys: frozenset[str] = frozenset()
    switches: tuple[tuple[str, str], ...] = ()


class RemoteState:
    """The remote the emulated DR16 sends: switches down, sticks centred, no key, at power-up."""

    def __init__(self) -> None:
        self.sticks = dict.fromkeys(STICKS, 0.0)
        self.switches = dict.fromkeys(SWITCHES, "down")
        self.keys: frozenset[str] = frozenset()
        self._moves: collections.deque[tuple[str, str]] = collections.deque()
        self._last_move_s = -math.inf

    def combine(self, inputs: Iterable[RemoteInput]) -> None:
        """This loop's state from every source's input (switches persist; sticks and keys do not)."""
        sticks = dict.fromkeys(STICKS, 0.0)
        keys: set[str] = set()
        for inp in inputs:
            for name, v in inp.sticks.items():
                sticks[name] = max(-1.0, min(1.0, sticks[name] + v))
            keys |= inp.keys
            self._moves.extend(inp.switches)
        self.sticks, self.keys = sticks, frozenset(keys)

    def move_switches(self, now_s: float, frame_s: float) -> None:
        """Apply the next queued switch move if the last one is at least one DBUS frame (frame_s) old at now_s (s)."""
        if self._moves and now_s - self._last_move_s >= frame_s - 1e-9:
            switch, position = self._moves.popleft()
            self.switches[switch] = position
            self._last_move_s = now_s

    def set_dbus(self, state: Mapping[str, object]) -> None:
        """A whole state as `wheelleg.remote.parse_dbus` gives it (a real receiver's frame)."""
        self.sticks = {k: float(state[k]) for k in STICKS}  # type: ignore[arg-type]
        self.switches = {k: str(state[k]) for k in SWITCHES}
        self._moves.clear()
        bits = int(state["keys"])  # type: ignore[call-overload]
        self.keys = frozenset(name for name, bit in KEYS.items() if bits & bit)

    def fields(self) -> dict[str, object]:
        """Keyword arguments of `Simulation.set_remote`."""
        # set_remote names the key bits its own way (REMOTE_KEYS, in bit order): go through the bit
        names = sorted(REMOTE_KEYS[KEYS[k].bit_length() - 1] for k in self.keys)
        return {**self.sticks, **self.switches, "keys": names}
