"""The gamepad path through SDL itself: a virtual game controller attached to the SDL library pygame
loaded (SDL_JoystickAttachVirtual), moved axis by axis, read back by `wheelleg.viewer.gamepad`."""

from __future__ import annotations

import ctypes
import sys

import pytest

from wheelleg.viewer.gamepad import GAMEPAD_BUTTONS, Gamepad
from wheelleg.viewer.remote_state import RemoteInput

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds pygame's SDL through /proc/self/maps")
SDL_JOYSTICK_TYPE_GAMECONTROLLER = 1


class VirtualPad:
    """A game controller that exists only inside SDL; axes and buttons by SDL's controller names."""

    def __init__(self):
        import pygame
        import pygame._sdl2.controller as ctl

        with open("/proc/self/maps") as maps:
            (path,) = {line.split()[-1] for line in maps if "libSDL2-2" in line or "libSDL2.so" in line}
        self.sdl = sdl = ctypes.CDLL(path)  # the very library pygame uses (already loaded: same handle)
        sdl.SDL_JoystickOpen.restype = ctypes.c_void_p
        sdl.SDL_JoystickSetVirtualAxis.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int16]
        sdl.SDL_JoystickSetVirtualButton.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
        sdl.SDL_JoystickClose.argtypes = [ctypes.c_void_p]
        self.index = sdl.SDL_JoystickAttachVirtual(SDL_JOYSTICK_TYPE_GAMECONTROLLER, 6, 15, 0)
        assert self.index >= 0, ctypes.c_char_p(sdl.SDL_GetError()).value
        self.joy = sdl.SDL_JoystickOpen(self.index)
        pygame.event.pump()
        # raw indices of SDL's standard names in the mapping SDL made for the virtual pad
        self.raw = {k: int(v[1:]) for k, v in ctl.Controller(self.index).get_mapping().items() if v[:1] in "ab" and v[1:].isdigit()}

    def axis(self, name: str, value: float) -> None:
        self.sdl.SDL_JoystickSetVirtualAxis(self.joy, self.raw[name], int(max(-32768, min(32767, value * 32767))))

    def button(self, name: str, down: bool) -> None:
        self.sdl.SDL_JoystickSetVirtualButton(self.joy, self.raw[name], int(down))

    def unplug(self) -> None:
        self.sdl.SDL_JoystickClose(self.joy)
        self.sdl.SDL_JoystickDetachVirtual(self.index)


@pytest.fixture
def pad():
    gp = Gamepad()
    vp = VirtualPad()
    yield gp, vp
    gp.close()


def test_gamepad_sticks_buttons_and_unplug(pad):
    gp, vp = pad
    assert gp.read() == RemoteInput(sticks=dict.fromkeys(("right_y", "right_x", "left_y", "left_x"), 0.0))
    assert gp.name  # the virtual controller was found and opened
    vp.axis("righty", -1.0)  # SDL's y points down: stick pushed away
    vp.axis("rightx", 0.05)  # inside the deadband: centred
    vp.axis("lefty", 0.54)  # half way towards you, past the deadband
    vp.button("a", True)
    vp.button("x", True)
    inp = gp.read()
    assert inp.sticks["right_y"] == pytest.approx(1.0, abs=1e-4)
    assert inp.sticks["right_x"] == 0.0
    assert inp.sticks["left_y"] == pytest.approx(-0.5, abs=1e-3)
    assert inp.switches == (("switch_right", "middle"),) and inp.keys == {"F"}
    assert gp.read().switches == ()  # a switch moves on the press, not while the button is held
    vp.button("a", False)
    vp.button("b", True)
    assert gp.read().switches == (("switch_right", "down"),)
    vp.unplug()
    assert gp.read() == RemoteInput() and gp.name == ""


def test_every_mapped_button_is_an_sdl_controller_button(pad):
    import pygame

    for b in GAMEPAD_BUTTONS:
        assert hasattr(pygame, f"CONTROLLER_BUTTON_{b.button}"), b


def test_gamepad_drives_the_robot_through_the_remote_mapper(pad):
    from wheelleg.viewer.session import Session

    gp, vp = pad
    s = Session(noise=False)

    def run(seconds: float) -> None:
        s.remote.combine([gp.read()])
        s.send_remote()
        s.advance(seconds)

    vp.button("b", True)  # S2 down: arms
    run(0.1)
    vp.button("b", False)
    vp.button("a", True)  # S2 middle: stand up
    run(2.5)
    assert s.status is not None and s.status.mode == "Balance"
    vp.axis("righty", -1.0)
    vp.axis("rightx", -1.0)  # stick left: turn left, positive yaw rate
    run(0.5)
    assert s.status.speed_cmd_m_s == pytest.approx(1.5) and s.status.yaw_rate_cmd_rad_s == pytest.approx(3.0)
