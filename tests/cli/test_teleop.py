"""Keyboard teleop through the emulated remote: the key map, the DBUS path, one scripted second."""

from __future__ import annotations

import pytest

from wheelleg import remote, teleop

UP, LEFT, PAGE_UP, ENTER = 265, 263, 266, 257


def test_key_map_holds_bits_and_switches():
    kb = teleop.KeyboardRemote(hold_s=0.6)
    assert kb.press(UP, 1.0) and kb.press(PAGE_UP, 1.0) and kb.press(ord("8"), 1.0)
    assert not kb.press(ord("Q"), 1.0)  # the viewer's own
    assert kb.keys(1.59) == remote.KEYS["W"] | remote.KEYS["SHIFT"]
    assert kb.keys(1.61) == 0  # released after the hold time
    assert kb.state(1.0)["switch_right"] == "middle"
    assert {teleop.VIEWER_KEYS[k][1] for k in (UP, 264, LEFT, 262)} == {"W", "S", "A", "D"}


def test_dbus_frame_round_trip_and_mapper():
    frame = remote.encode_dbus(switch_right="middle", keys=remote.KEYS["W"] | remote.KEYS["A"], right_x=0.5)
    assert len(frame) == remote.FRAME_LEN
    state = remote.parse_dbus(frame)
    assert state["switch_right"] == "middle" and state["keys"] == 0b101
    assert state["right_x"] == pytest.approx(330 / 660)
    m = remote.RemoteMapper()
    c = m.update(remote.encode_dbus(switch_right="middle", keys=remote.KEYS["W"]), 0.014)
    assert not c.enable  # not armed: S2 was never seen down
    m.update(remote.encode_dbus(), 0.014)  # S2 down arms
    c = m.update(frame, 0.014)
    assert c.enable and c.speed_m_s == pytest.approx(1.5)
    # right stick 0.5 (deadband removed) minus key A (turn left): clamp(0.4737 − 1) → left, +yaw
    assert c.yaw_rate_rad_s == pytest.approx(3.0 * (1.0 - (0.5 - 0.05) / 0.95), rel=1e-3)
    for _ in range(10):
        m.update(remote.encode_dbus(switch_right="middle", keys=remote.KEYS["SHIFT"]), 0.014)
    assert m.update(None, 0.014).leg_length_m == pytest.approx(0.18 + 0.2 * 0.14, abs=1e-6)


def test_one_second_of_scripted_teleop():
    tele = teleop.Teleop(noise=False)
    assert tele.frame_periods == 7  # one DBUS frame per 14 ms at 500 Hz
    events = {0.0: [ord("8")], 0.1: [ord("7")], 0.2: [ord("8")]}  # middle before arming does nothing
    events.update({0.4 + 0.1 * k: [UP] for k in range(6)})  # auto-repeat of a held key
    log = tele.run(1.0, events)
    t, enable, speed = log.time_s, log.command("enable"), log.command("speed_m_s")
    assert len(log) == 504  # 72 frames of 7 periods
    assert not enable[t < 0.19].any() and enable[t > 0.25].all()
    assert (speed[(t > 0.45) & (t < 0.95)] == 1.5).all() and speed[t < 0.4].max() == 0.0
    assert tele.sim.controller.mode == "Balance"
    assert log["truth_forward_vel_m_s"][-1] > 0.5
    assert tele.last is not None and tele.last.mode == "Balance" and 20.0 < tele.last.support_n[0] < 27.0
    names, values = tele.last.text()
    assert "F_N" in names and "Balance" in values


def test_view_loop_with_a_stand_in_viewer(monkeypatch):
    """`wheelleg view`'s loop without a display: mujoco.viewer.launch_passive replaced by a
    handle that presses keys through the key callback the viewer would call, runs 60
    frames, and keeps the overlay texts."""
    import mujoco.viewer

    class Handle:
        def __init__(self, model, data, key_callback):
            self.model, self.data, self.key = model, data, key_callback
            self.frames, self.texts = 0, []

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            # arm (S2 down is the default), enable at frame 2, drive from frame 10
            if self.frames == 2:
                self.key(ord("8"))
            if self.frames >= 10:
                self.key(UP)
            self.frames += 1
            return self.frames <= 60

        def lock(self):
            import contextlib

            return contextlib.nullcontext()

        def set_texts(self, texts):
            self.texts.append(texts)

        def sync(self):
            pass

    handles = []

    def launch_passive(model, data, *, key_callback=None, **kwargs):
        handles.append(Handle(model, data, key_callback))
        return handles[-1]

    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    assert teleop.view(noise=False) == 0
    (h,) = handles
    assert len(h.texts) == 60
    font, pos, names, values = h.texts[-1]
    assert "F_N" in names and "Balance" in values
    # it drove: the data the viewer shows is the simulation's, moved forward
    assert h.data.qpos[0] > 0.1
