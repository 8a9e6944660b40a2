"""A real DR16 receiver on a USB-serial adapter: DBUS bytes → the core's parser → the remote's state.

The DR16 sends an 18-byte frame every 14 ms at 100 kbit/s, 8 data bits, even
parity (≈ 2 ms of bytes, then ≈ 12 ms of idle line). Like the firmware
(rust/firmware `read_until_idle`), a frame ends where the line goes idle; a
chunk that does not parse (a glued or cut frame, noise) is searched byte by
byte for 18 bytes that do. The parser is the core's (`wheelleg.remote.parse_dbus`,
rust/core/src/protocol/dbus.rs): the very code the robot runs.

The line is inverted (idle low): the adapter must invert RX (README).
"""

from __future__ import annotations

import threading
import time
from typing import Any

from wheelleg.remote import FRAME_LEN, parse_dbus

#: DBUS line settings (the receiver reads one stop bit, so an 8E2 sender reads as well)
BAUD = 100_000
#: Idle time that ends a frame, s: far above one byte (0.11 ms), far below the frame gap (≈ 12 ms).
IDLE_GAP_S = 0.003


class DbusFramer:
    """Bytes as they arrive → parsed DBUS states; `idle()` marks a gap in the line (end of frame)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.good_frames = 0
        self.dropped_bytes = 0
        self.last_error = ""

    def feed(self, data: bytes) -> list[Any]:
        """States of the whole frames in the bytes so far (bytes that fit no frame are dropped)."""
        self._buf += data
        states: list[Any] = []  # parse_dbus's dicts
        while len(self._buf) >= FRAME_LEN:
            try:
                states.append(parse_dbus(bytes(self._buf[:FRAME_LEN])))
            except ValueError as e:  # not a frame here: slide by one byte (resync by validation)
                self.last_error = str(e)
                del self._buf[0]
                self.dropped_bytes += 1
                continue
            del self._buf[:FRAME_LEN]
            self.good_frames += 1
        return states

    def idle(self) -> None:
        """The line went idle: what is buffered is a cut frame (resync on the inter-frame gap)."""
        self.dropped_bytes += len(self._buf)
        self._buf.clear()


class SerialRemote:
    """Reads a DR16 on `port` in a thread; `latest()` gives the newest good state and its age."""

    def __init__(self, port: str) -> None:
        import serial  # pyserial, extra [view]

        self._errors = (serial.SerialException, OSError)
        try:
            self._port = serial.Serial(
                port, baudrate=BAUD, parity=serial.PARITY_EVEN, stopbits=serial.STOPBITS_ONE, bytesize=serial.EIGHTBITS,
                timeout=IDLE_GAP_S,
            )  # fmt: skip
        except self._errors as e:
            raise OSError(f"--remote-serial {port}: cannot open the serial port ({e})") from None
        self.port = port
        self.framer = DbusFramer()
        self._lock = threading.Lock()
        self._state: dict[str, Any] | None = None
        self._t_state = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read_loop, name="dr16-serial", daemon=True)
        self._thread.start()

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._port.read(FRAME_LEN)
            except self._errors:  # the adapter was unplugged: the link times out in the mapper
                if self._stop.is_set():
                    return
                time.sleep(0.1)
                continue
            if not data:  # the read timed out: the line is idle
                self.framer.idle()
                continue
            states = self.framer.feed(data)
            if states:
                with self._lock:
                    self._state, self._t_state = states[-1], time.monotonic()

    def latest(self) -> tuple[dict[str, Any] | None, float]:
        """(newest good state or None, its age in s)."""
        with self._lock:
            return self._state, time.monotonic() - self._t_state

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._port.close()
