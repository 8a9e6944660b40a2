"""A DR16 on a serial line: DBUS frames written into a pty at the receiver's pace, read back through
pyserial and the core's parser by `wheelleg.viewer.serial_remote`, with cut frames and noise between."""

from __future__ import annotations

import os
import threading
import time

import pytest

from wheelleg.remote import KEYS, NEUTRAL, encode_dbus
from wheelleg.viewer.serial_remote import DbusFramer, SerialRemote

FRAME_PERIOD_S = 0.014


def frame(**fields) -> bytes:
    return encode_dbus(dict(NEUTRAL, **fields))


def test_framer_resyncs_by_validation_and_on_the_gap():
    f = DbusFramer()
    a, b = frame(right_y=0.5), frame(switch_right="middle", keys=KEYS["F"])
    assert f.feed(a[:7]) == [] and [s["right_y"] for s in f.feed(a[7:])] == [pytest.approx(0.5, abs=2e-3)]
    # noise before a frame: slid over byte by byte until 18 bytes parse
    states = f.feed(b"\xff\x00\x13" + b)
    assert [s["switch_right"] for s in states] == ["middle"] and states[0]["keys"] == KEYS["F"]
    assert f.dropped_bytes == 3
    # a cut frame, then the line goes idle: dropped at the gap, the next frame reads whole
    f.feed(a[:10])
    f.idle()
    assert [s["switch_right"] for s in f.feed(b)] == ["middle"]
    assert f.good_frames == 3 and f.dropped_bytes == 13


def test_framer_rejects_what_the_core_rejects():
    bad = bytearray(frame())
    bad[5] &= 0b11001111  # switch_right bits = 0: no such position
    f = DbusFramer()
    assert f.feed(bytes(bad)) == [] and "switch_right" in f.last_error


@pytest.fixture
def pty_remote():
    """A SerialRemote on the slave end of a pty; the test writes the DR16's bytes into the master."""
    master, slave = os.openpty()
    remote = SerialRemote(os.ttyname(slave))
    yield master, remote
    remote.close()
    os.close(master)
    os.close(slave)


def feed(master: int, frames: list[bytes], cut_after: int | None = None) -> None:
    """One frame every 14 ms, each written in two pieces (as a USB adapter delivers them).

    The pieces go back to back: a pause between them longer than the framer's idle gap
    (3 ms, which a sleep on a loaded machine can take) would be a real cut frame."""
    for i, fr in enumerate(frames):
        if i == cut_after:
            os.write(master, fr[:11])  # a frame cut short, then the gap
        else:
            os.write(master, fr[:9])
            os.write(master, fr[9:])
        time.sleep(FRAME_PERIOD_S)


def test_serial_remote_through_a_pty(pty_remote):
    master, remote = pty_remote
    assert remote.latest()[0] is None
    frames = [frame(switch_right="down")] * 5 + [frame(switch_right="middle", right_y=1.0)] * 10
    feed(master, frames, cut_after=7)
    time.sleep(0.05)
    state, age_s = remote.latest()
    assert state is not None and state["switch_right"] == "middle" and state["right_y"] == 1.0
    assert remote.framer.good_frames == len(frames) - 1 and remote.framer.dropped_bytes == 11
    time.sleep(0.1)  # the line stays silent: the state ages (the viewer then reports the receiver offline)
    assert remote.latest()[1] > age_s + 0.09


def test_a_port_that_does_not_open_is_named():
    with pytest.raises(OSError, match="/dev/does-not-exist"):
        SerialRemote("/dev/does-not-exist")


def test_serial_frames_stand_the_robot_up_and_drive_it(pty_remote):
    from wheelleg.viewer.session import Session

    master, remote = pty_remote
    s = Session(noise=False)
    script = [frame(switch_right="down")] * 5 + [frame(switch_right="middle")] * 20 + [frame(switch_right="middle", right_y=1.0)] * 5
    writer = threading.Thread(target=feed, args=(master, script))
    writer.start()
    t_end = time.monotonic() + 5.0
    while writer.is_alive() and time.monotonic() < t_end:
        state, age_s = remote.latest()
        if state is not None:
            s.remote.set_dbus(state)
        s.send_remote(state is not None and age_s < 0.05)
        s.advance(0.1)  # 0.1 s simulated per loop: the robot stands up while the frames come
    writer.join()
    state, _ = remote.latest()
    s.remote.set_dbus(state)
    s.send_remote()
    s.advance(2.0)
    assert s.status is not None and s.status.mode == "Balance" and s.status.speed_cmd_m_s == pytest.approx(1.5)
