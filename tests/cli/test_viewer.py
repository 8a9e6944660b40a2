"""`wheelleg view` without a window: the key map, key state → remote, the real-time pacer, the session."""

from __future__ import annotations

import glfw
import pytest

from wheelleg.sim.metrics import MODE_CODES
from wheelleg.viewer import keys
from wheelleg.viewer.remote_state import RemoteInput, RemoteState
from wheelleg.viewer.session import MAX_LAG_S, Pacer, Session


def test_no_remote_key_is_a_mujoco_viewer_binding():
    used = [code for b in keys.KEYMAP for code in b.keys]
    assert len(used) == len(set(used)), "a key bound twice"
    assert not set(used) & keys.MUJOCO_BINDINGS
    # the binding set is MuJoCo's: every flag shortcut of mjVISSTRING / mjRNDSTRING is in it
    import mujoco

    for row in (*mujoco.mjVISSTRING, *mujoco.mjRNDSTRING):
        if len(row[2]) == 1:
            assert ord(row[2].upper()) in keys.MUJOCO_BINDINGS, row
    for code in (glfw.KEY_LEFT_CONTROL, glfw.KEY_LEFT_SHIFT, glfw.KEY_TAB, glfw.KEY_W, glfw.KEY_0, glfw.KEY_F1, glfw.KEY_SPACE):
        assert code in keys.MUJOCO_BINDINGS


def test_help_is_the_table():
    text = keys.help_text()
    for b in keys.KEYMAP:
        assert f"{b.names}" in text and b.doc in text
    assert len([ln for ln in text.splitlines() if ln.startswith("  ")]) == len(keys.KEYMAP) + len(keys.MUJOCO_NOTES)


class FakeWindow:
    """Key state as GLFW's get_key reports it (the real window is tested in test_view_xwindow.py)."""

    def __init__(self):
        self.down: set[int] = set()

    def get_key(self, window, code):
        return glfw.PRESS if code in self.down else glfw.RELEASE


def test_keyboard_held_state_taps_and_auto_repeat(monkeypatch):
    monkeypatch.setattr(glfw, "get_current_context", lambda: "window")
    win = FakeWindow()
    kb = keys.KeyboardInput(get_key=win.get_key)
    kb.on_key(glfw.KEY_UP)  # first press: the window becomes known
    win.down = {glfw.KEY_UP}
    held, pressed = kb.poll()
    assert held == {glfw.KEY_UP} and pressed == [glfw.KEY_UP]
    kb.on_key(glfw.KEY_UP)  # auto-repeat of the held key: held, not a new press
    assert kb.poll() == ({glfw.KEY_UP}, [])
    win.down = set()
    assert kb.poll() == (set(), [])  # released: nothing held (no hold timer)
    kb.on_key(glfw.KEY_7)  # a tap shorter than one poll still counts once
    assert kb.poll() == ({glfw.KEY_7}, [glfw.KEY_7])
    assert kb.poll() == (set(), [])
    kb.on_key(glfw.KEY_Q)  # MuJoCo's key: not the remote's
    assert kb.poll() == (set(), [])
    kb.on_key(glfw.KEY_8)  # two taps within one poll: both, in the order pressed
    kb.on_key(glfw.KEY_7)
    assert kb.poll()[1] == [glfw.KEY_8, glfw.KEY_7]


def test_remote_input_of_keys():
    held = {glfw.KEY_UP, glfw.KEY_DELETE, glfw.KEY_HOME, glfw.KEY_KP_8}
    inp, commands = keys.remote_input(held, [glfw.KEY_7, glfw.KEY_8, glfw.KEY_F9])
    assert inp.sticks == {"right_y": 1.0, "right_x": -1.0}  # Up and KP 8 together: still full deflection
    assert inp.keys == {"SHIFT"} and inp.switches == (("switch_right", "down"), ("switch_right", "middle"))
    assert commands == ["pause"]


def test_remote_state_adds_sources_and_keeps_switches():
    rs = RemoteState()
    rs.combine(
        [
            RemoteInput(sticks={"right_y": 0.7}, switches=(("switch_right", "up"), ("switch_right", "middle"))),
            RemoteInput(sticks={"right_y": 0.6}, keys=frozenset({"CTRL"})),
        ]
    )
    f = rs.fields()
    assert f["right_y"] == 1.0 and f["switch_right"] == "down" and f["keys"] == ["Ctrl"]
    # switch moves go out one per DBUS frame, so the mapper sees each position
    rs.move_switches(1.0, 0.014)
    assert rs.switches["switch_right"] == "up"
    rs.move_switches(1.01, 0.014)
    assert rs.switches["switch_right"] == "up"  # less than a frame later: not yet
    rs.move_switches(1.014, 0.014)
    assert rs.switches["switch_right"] == "middle"
    rs.combine([RemoteInput()])
    rs.move_switches(2.0, 0.014)
    assert rs.fields()["right_y"] == 0.0 and rs.fields()["switch_right"] == "middle" and rs.fields()["keys"] == []


def test_two_switch_presses_in_one_loop_still_arm():
    """7 then 8 before a single frame went out: S2 down reaches the mapper first, then middle enables."""
    s = Session(noise=False)
    inp, _ = keys.remote_input(set(), [glfw.KEY_7, glfw.KEY_8])
    s.remote.combine([inp])
    for _ in range(5):
        s.send_remote()
        s.advance(s.frame_s)
    assert s.status is not None and s.status.enable


def test_pacer_real_time_pause_rate_and_lag():
    p = Pacer(1.0)
    assert p.due_s(10.0, 0.0) == 0.0
    assert p.due_s(10.05, 0.0) == pytest.approx(0.05)
    assert p.due_s(10.5, 0.05) == pytest.approx(MAX_LAG_S)  # fell behind: the debt is capped
    p.set_rate(0.5)
    p.due_s(11.0, 1.0)
    assert p.due_s(11.2, 1.0) == pytest.approx(0.1)
    p.toggle_pause()
    assert p.due_s(12.0, 1.1) == 0.0
    p.toggle_pause()
    assert p.due_s(12.1, 1.1) == 0.0 and p.due_s(12.3, 1.1) == pytest.approx(0.1)
    p.step_rate(up=True)
    p.step_rate(up=True)
    p.step_rate(up=True)
    assert p.rate == 2.0  # the top of RATES
    with pytest.raises(ValueError, match="real-time factor"):
        Pacer(3.0)


def test_pacer_measures_the_real_time_factor():
    p = Pacer(1.0)
    for k in range(11):
        p.due_s(k * 0.1, k * 0.05)  # simulated time advancing at half the wall clock
    assert p.measured() == pytest.approx(0.5)


def test_session_arms_stands_and_drives_through_the_remote():
    s = Session(noise=False, keep_log=True)
    assert s.frame_s == pytest.approx(0.014)
    for switch_right, seconds in (("down", 0.1), ("middle", 2.5)):
        s.remote.combine([RemoteInput(switches=(("switch_right", switch_right),))])
        s.send_remote()
        s.advance(seconds)
    assert s.status is not None and s.status.mode == "Balance" and s.status.enable
    s.remote.combine([RemoteInput(sticks={"right_y": 1.0})])
    s.send_remote()
    s.advance(1.0)
    log = s.log()
    assert log is not None and log.time_s[-1] == pytest.approx(3.6 - s.sim.period_s)
    assert log.command("speed_m_s")[-1] == pytest.approx(1.5)
    assert log["truth_forward_vel_m_s"][-1] > 0.5
    assert round(float(log.telemetry("mode")[-1])) == MODE_CODES["Balance"]
    s.send_remote(online=False)  # the receiver stops: the mapper brakes (holding), as on the robot
    s.advance(0.5)
    assert s.status.link == "holding" and s.status.speed_cmd_m_s < 1.5
    s.reset()
    assert s.sim.time_s == 0.0 and s.remote.switches["switch_right"] == "down"


def test_viewer_commands_pause_step_rate_camera_reset():
    from wheelleg.viewer.window import Viewer

    v = Viewer(Session(noise=False, keep_log=True))
    v._command("pause")
    assert v.pacer.paused and v.pacer.due_s(1.0, 0.0) == 0.0
    v._command("step")  # one DBUS frame of control periods
    v._command("step")
    assert v.session.sim.time_s == pytest.approx(2 * v.session.frame_s)
    v._command("slower")
    assert v.pacer.rate == 0.5
    v._command("faster")
    v._command("faster")
    assert v.pacer.rate == 2.0
    v._command("camera")
    assert not v.tracking and v._camera_dirty
    log = v.log()
    assert log is not None and len(log) == 14 and log["viewer_camera_lookat_m"].shape == (14, 3)
    v._command("reset")
    assert v.session.sim.time_s == 0.0
    v._command("pause")
    assert not v.pacer.paused
    v._command("step")  # running: a step does nothing
    assert v.session.sim.time_s == 0.0
