"""The emulated DJI DT7 remote for teleop (docs/remote.md).

The DBUS codec and the remote → Command mapper are the core's
(rust/core/src/protocol/dbus.rs, rust/core/src/remote_map.rs, through
``wheelleg._native``): a remote state is a dict (sticks in [−1, 1], switches
"up"/"middle"/"down", ``keys`` a bit-field of KEYS), frames are 18 bytes, the
mapper gives `wheelleg.Command`. This module only adds the names teleop needs.
"""

from __future__ import annotations

from typing import Any

from wheelleg._native import RemoteMapper, encode_dbus, parse_dbus

__all__ = ["FRAME_LEN", "KEYS", "NEUTRAL", "RemoteMapper", "encode_dbus", "parse_dbus"]

#: Keyboard bits of the DBUS frame (DJI KEY_PRESSED_OFFSET_*; rust/core/src/protocol/dbus.rs `keys`).
KEYS = {k: 1 << i for i, k in enumerate(("W", "S", "A", "D", "SHIFT", "CTRL", "Q", "E", "R", "F", "G", "Z", "X", "C", "V", "B"))}
FRAME_LEN = 18
#: Sticks centred, both switches down (DJI's "off"), no mouse, no keys.
NEUTRAL: dict[str, Any] = {
    "right_x": 0.0, "right_y": 0.0, "left_x": 0.0, "left_y": 0.0,
    "switch_left": "down", "switch_right": "down",
    "mouse_x": 0, "mouse_y": 0, "mouse_z": 0, "mouse_left": False, "mouse_right": False,
    "keys": 0, "dial": None,
}  # fmt: skip
