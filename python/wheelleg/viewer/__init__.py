"""`wheelleg view`: MuJoCo's viewer in real time, driven through the emulated DJI DT7 remote.

- keys: the key map (one table: the code, `wheelleg view --keys` and the README);
- remote_state: keyboard / gamepad inputs added up into one remote state;
- gamepad: a USB pad through SDL (pygame); serial_remote: a real DR16 on a serial port;
- session: the Simulation paced by the wall clock; window: the viewer loop.
"""

from wheelleg.viewer.keys import KEYMAP, help_text
from wheelleg.viewer.window import view

__all__ = ["KEYMAP", "help_text", "view"]
