"""`wheelleg view`: MuJoCo's passive viewer on a real-time Session.

Rules that keep it from hanging (MuJoCo's viewer draws on its own thread):
- under `viewer.lock()` only plain reads and writes (key state, the camera),
  never a call that waits for the drawing thread: `set_texts` waits until the
  drawing thread took the previous text, and the drawing thread needs the lock
  first;
- the overlay is refreshed OVERLAY_PERIOD_S apart by its own thread, after
  re-checking `is_running()` (`_Overlay`);
- the simulation runs outside the lock (the drawing thread only reads the
  copy `sync()` makes);
- the viewer's thread deletes its C++ side (mutex included) right after the
  window closes, while this thread may still be waiting in `lock()`/`sync()`
  (both release the GIL): `_destroy_after` holds that deletion back until this
  side is done with the handle;
- Ctrl-C only sets a flag (`_interrupt_sets`): a KeyboardInterrupt raised inside
  `launch_passive` loses the handle, and the process crashed at exit;
- after `close()` the viewer's thread is joined before the interpreter exits
  (GLFW is torn down at exit; a viewer thread still deleting its window then
  crashes the process).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.sim import Log
from wheelleg.video import aim_tracking_camera
from wheelleg.viewer import keys
from wheelleg.viewer.remote_state import RemoteInput
from wheelleg.viewer.session import Pacer, Session

#: The line printed when the loop starts (tests wait for it).
RUNNING = "wheelleg view: running"
#: Seconds between overlay updates (5 Hz).
OVERLAY_PERIOD_S = 0.2
#: Loop period aimed at, s (a frame of the viewer's 60 Hz).
LOOP_PERIOD_S = 1.0 / 60.0
#: Longest simulated stretch run in one loop, s (keeps keys and window responsive when behind).
MAX_CHUNK_S = 0.05
#: A serial remote whose last good frame is older than this is offline (the firmware's monitor), s.
SERIAL_TIMEOUT_S = 0.05


class Viewer:
    """One `wheelleg view` run: inputs → remote → simulation → window, until the window closes."""

    def __init__(self, session: Session, rate: float = 1.0, gamepad: Any = None, serial: Any = None):
        self.session = session
        self.pacer = Pacer(rate)
        self.keyboard = keys.KeyboardInput()
        self.gamepad = gamepad
        self.serial = serial
        self.tracking = True
        self._camera_dirty = True
        self.frames = 0
        #: simulated and wall seconds of the loop while not paused (the run's real-time factor)
        self.sim_run_s = 0.0
        self.wall_run_s = 0.0
        self._overlay: _Overlay | None = None
        self._lookat = (0.0, 0.0, 0.0)  # the viewer camera's look-at point, m (read under the lock)
        #: (control periods, look-at point) per loop: where the camera looked while those periods ran
        self.camera_track: list[tuple[int, tuple[float, float, float]]] = []
        #: set by Ctrl-C (SIGINT): the loop ends at its next turn
        self.interrupted = False

    # -- one loop ------------------------------------------------------------------------------------
    def _inputs(self, handle: Any) -> bool:
        """Keys, pad and serial → the session's remote; False when the window has gone."""
        with handle.lock():
            if not handle.is_running():
                return False
            held, pressed = self.keyboard.poll()
            if self._camera_dirty:
                self._aim_camera(handle)
            x, y, z = (float(v) for v in handle.cam.lookat)
            self._lookat = (x, y, z)
        kb, commands = keys.remote_input(held, pressed)
        for command in commands:
            self._command(command)
        if self.serial is not None:
            state, age_s = self.serial.latest()
            online = state is not None and age_s < SERIAL_TIMEOUT_S
            if online:
                self.session.remote.set_dbus(state)
            self.session.send_remote(online)
        else:
            sources: list[RemoteInput] = [kb]
            if self.gamepad is not None:
                sources.append(self.gamepad.read())
            self.session.remote.combine(sources)
            self.session.send_remote()
        return True

    def _aim_camera(self, handle: Any) -> None:
        import mujoco

        if self.tracking:
            aim_tracking_camera(handle.cam, self.session.sim.model)
        else:  # free camera where the tracking one was
            handle.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera_dirty = False

    def _command(self, command: str) -> None:
        if command == "camera":
            self.tracking, self._camera_dirty = not self.tracking, True
        elif command == "pause":
            self.pacer.toggle_pause()
        elif command == "step" and self.pacer.paused:
            n = self.session.advance(self.session.frame_s)
            self.camera_track.append((n, self._lookat))
        elif command in ("slower", "faster"):
            self.pacer.step_rate(up=command == "faster")
        elif command == "reset":
            self.session.reset()
            self.pacer.restart()

    def log(self) -> Log | None:
        """The session's Log plus ``viewer_camera_lookat_m`` (n, 3): where the viewer's camera looked, m."""
        log = self.session.log()
        if log is None:
            return None
        lookat = np.repeat(np.array([p for _, p in self.camera_track]), [n for n, _ in self.camera_track], axis=0)
        return Log({**{k: log[k] for k in log.names}, "viewer_camera_lookat_m": lookat}, log.meta)

    def overlay(self) -> tuple[str, str]:
        rows = [("real time", f"{self.pacer.measured():.2f}x (set {self.pacer.rate:g}x)" + ("  PAUSED" if self.pacer.paused else ""))]
        rows.append(("camera", "tracking" if self.tracking else "free"))
        if self.gamepad is not None:
            rows.append(("gamepad", self.gamepad.name or "none"))
        if self.serial is not None:
            rows.append(("DR16", f"{self.serial.port}, {self.serial.framer.good_frames} frames"))
        if self.session.status is not None:
            rows += self.session.status.lines()
        return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)

    def loop(self, handle: Any) -> None:
        """Until the window closes: inputs, the simulated time due, `sync()`; the overlay runs beside it."""
        overlay = self._overlay = _Overlay(handle, self.overlay)
        overlay.start()
        print(f"{RUNNING}: Ctrl+Q or closing the window quits", flush=True)
        try:
            t_last = time.perf_counter()
            while handle.is_running() and not self.interrupted:
                t = time.perf_counter()
                if not self._inputs(handle):
                    break
                due = self.pacer.due_s(t, self.session.sim.time_s)
                n = self.session.advance(min(due, MAX_CHUNK_S))
                if n:
                    self.camera_track.append((n, self._lookat))
                if not self.pacer.paused:
                    self.sim_run_s += n * self.session.sim.period_s
                    self.wall_run_s += t - t_last
                t_last = t
                handle.sync()
                self.frames += 1
                rest = LOOP_PERIOD_S - (time.perf_counter() - t)
                if rest > 0:
                    time.sleep(rest)
        finally:
            overlay.stop()


class _Overlay(threading.Thread):
    """Hands the overlay text to the viewer every OVERLAY_PERIOD_S, off the simulation's thread.

    `set_texts` returns once the drawing thread has taken the previous text, one
    drawn frame later (up to a second with software GL on a busy machine): on the
    simulation's thread that wait would tie the physics to the drawing rate.
    It is called only while the viewer runs and never under its lock; the
    viewer draws one last frame after Quit or a window close, which releases
    a call waiting then.
    """

    def __init__(self, handle: Any, text: Callable[[], tuple[str, str]]):
        super().__init__(name="wheelleg-overlay", daemon=True)
        self._handle, self._text = handle, text
        self._done = threading.Event()
        self.updates = 0

    def run(self) -> None:
        import mujoco

        font, grid = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT
        while not self._done.wait(OVERLAY_PERIOD_S) and self._handle.is_running():
            left, right = self._text()
            self._handle.set_texts((font, grid, left, right))
            self.updates += 1

    def stop(self) -> None:
        """Stop, and wait for a call in progress (before the viewer is closed from this side)."""
        self._done.set()
        self.join(timeout=5.0)


@contextlib.contextmanager
def _destroy_after(released: threading.Event):
    """Viewers launched inside delete their C++ side only once `released` is set (or after 30 s)."""
    import mujoco.viewer

    base = mujoco.viewer._Simulate

    class _Simulate(base):  # type: ignore[misc, valid-type]
        def destroy(self) -> None:
            released.wait(timeout=30.0)
            super().destroy()

    mujoco.viewer._Simulate = _Simulate  # read once, when launch_passive builds the viewer
    try:
        yield
    finally:
        mujoco.viewer._Simulate = base


@contextlib.contextmanager
def _interrupt_sets(viewer: Viewer):
    """Ctrl-C sets `viewer.interrupted` instead of raising wherever the main thread happens to be
    (inside launch_passive, a KeyboardInterrupt would lose the viewer's handle); a second one raises."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_sigint(*_: object) -> None:
        if viewer.interrupted:  # a second Ctrl-C: the loop did not get to end (MuJoCo stuck loading)
            raise KeyboardInterrupt
        viewer.interrupted = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _join_viewer_thread() -> None:
    """Wait for launch_passive's thread to finish tearing the window down."""
    for t in threading.enumerate():
        if t is not threading.current_thread() and "_launch_internal" in t.name:
            t.join(timeout=5.0)


def view(
    scene: str | Path = "scene.xml",
    keyframe: str = "standing",
    seed: int = 0,
    noise: bool = True,
    *,
    log_path: str | Path | None = None,
    rate: float = 1.0,
    gamepad: bool = False,
    serial_port: str | None = None,
    launch: Callable[..., Any] | None = None,
) -> int:
    """Open the viewer and drive the robot until the window closes (Quit, close, Ctrl-C); 0 on a clean end."""
    import mujoco.viewer

    session = Session(scene, keyframe, seed, noise, keep_log=log_path is not None)
    pad = serial = None
    if gamepad:
        from wheelleg.viewer.gamepad import Gamepad

        pad = Gamepad()
    if serial_port is not None:
        from wheelleg.viewer.serial_remote import SerialRemote

        serial = SerialRemote(serial_port)
    viewer = Viewer(session, rate, pad, serial)
    print(keys.help_text(), flush=True)
    launch = launch or mujoco.viewer.launch_passive
    released = threading.Event()
    try:
        with _destroy_after(released), _interrupt_sets(viewer):
            handle = launch(session.sim.model, session.sim.data, key_callback=viewer.keyboard.on_key)
            try:
                viewer.loop(handle)
            finally:
                handle.close()
                released.set()
                _join_viewer_thread()
        if viewer.interrupted:
            print("wheelleg view: interrupted", flush=True)
    finally:
        if serial is not None:
            serial.close()
        if pad is not None:
            pad.close()
        log = viewer.log()
        if log_path is not None and log is not None:
            print(f"wheelleg view: log of {log.time_s[-1]:.2f} s written to {log.save(log_path)}", flush=True)
        rtf = viewer.sim_run_s / viewer.wall_run_s if viewer.wall_run_s > 0 else 0.0
        print(
            f"wheelleg view: {viewer.sim_run_s:.2f} s simulated in {viewer.wall_run_s:.2f} s of wall clock: "
            f"real-time factor {rtf:.2f} (set {viewer.pacer.rate:g}), {viewer.frames} loops, "
            f"{viewer._overlay.updates if viewer._overlay else 0} overlay updates",
            flush=True,
        )
    return 0
