"""An MP4 of a recorded run: offscreen MuJoCo rendering of the Log's poses, a camera tracking the base.

Frames are taken every N-th control period, N = round(control_hz / fps), and
written at control_hz / N frames per second, so the video plays in real time.
The OpenGL context is made here, not by `mujoco.Renderer`: MuJoCo picks its
backend when it is imported, and a command-line run should render without a
display whatever MUJOCO_GL said then. Backend order: MUJOCO_GL if it names
egl or osmesa, else EGL, then OSMesa (Debian: libosmesa6), then GLFW.
"""

from __future__ import annotations

import importlib
import json
import math
import os
from pathlib import Path

import mujoco
import numpy as np

from wheelleg.replay import Replayer
from wheelleg.sim.log import Log
from wheelleg.sim.metrics import MODE_CODES
from wheelleg.sim.variant import load_variant

DEFAULT_FPS = 30.0
_MODE_NAMES = {v: k for k, v in MODE_CODES.items()}


class RenderUnavailable(RuntimeError):
    """No offscreen OpenGL backend could be started (message says which were tried and why)."""


def _gl_context(width: int, height: int):
    """A current offscreen GL context of at least width × height pixels."""
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    order = [wanted] if wanted in ("egl", "osmesa", "glfw") else ["egl", "osmesa", "glfw"]
    errors = []
    for backend in order:
        try:
            ctx = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
            ctx.make_current()
            return ctx
        except Exception as e:  # each backend fails in its own way (ImportError, OSError, RuntimeError...)
            errors.append(f"{backend}: {type(e).__name__}: {e}")
    raise RenderUnavailable("no offscreen OpenGL: " + "; ".join(errors) + " (on Debian: apt-get install libosmesa6)")


def aim_tracking_camera(camera: mujoco.MjvCamera, model: mujoco.MjModel) -> None:
    """The camera of the videos and of `wheelleg view`: tracking the base from ahead and to the right."""
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = int(model.body("base").id)
    camera.fixedcamid = -1
    camera.distance = 1.2  # m
    camera.azimuth = 120.0  # deg: from the right, ahead of the robot
    camera.elevation = -15.0  # deg


class OffscreenRenderer:
    """RGB frames of a model from a tracking camera; close() it (or use `with`)."""

    def __init__(self, model: mujoco.MjModel, width: int = 320, height: int = 240, shadows: bool = False):
        self.model, self.width, self.height = model, width, height
        # the offscreen buffer is as large as the model allows; grow it before the context exists
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self._ctx = _gl_context(width, height)
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        # software GL: shadows and floor reflections cost ~5x the rest of a frame
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = shadows
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self.camera = mujoco.MjvCamera()
        aim_tracking_camera(self.camera, model)

    def render(self, data: mujoco.MjData, text: str = "") -> np.ndarray:
        """One frame (height, width, 3) uint8 of `data`'s pose, `text` in the bottom-left corner."""
        mujoco.mjv_updateScene(self.model, data, self._opt, self._pert, self.camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._con)
        if text:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, self._rect, text, "", self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        if self._con is not None:
            self._con.free()
            self._con = None
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def frame_rows(log: Log, fps: float = DEFAULT_FPS) -> tuple[np.ndarray, float]:
    """Indices of the Log rows that become frames, and the video frame rate (frames/s) that keeps real time."""
    dt = float(np.median(np.diff(log.time_s))) if len(log) > 1 else 1.0 / DEFAULT_FPS
    every = max(1, round(1.0 / (dt * fps)))
    return np.arange(0, len(log), every), 1.0 / (dt * every)


def overlay_text(log: Log, row: int) -> str:
    """Time, mode, leg lengths and support forces of one row, for the frame's corner."""
    lines = [f"t {log.time_s[row]:5.2f} s"]
    if "mode" in log.telemetry_names:
        lines.append(_MODE_NAMES.get(int(round(float(log.telemetry("mode")[row]))), "?"))
        lines.append(f"L0 {log.telemetry('l0_m_l')[row]:.3f} / {log.telemetry('l0_m_r')[row]:.3f} m")
        lines.append(f"F_N {log.telemetry('support_n_l')[row]:4.0f} / {log.telemetry('support_n_r')[row]:4.0f} N")
    return "\n".join(lines)


def _model(log: Log, scene: str | Path | None) -> mujoco.MjModel:
    """The model the run used: its scene, as the robot variant it names (wheelleg.sim.variant) if any."""
    robot = json.loads(str(log.meta["robot"])) if "robot" in log.meta else None
    return load_variant(scene if scene is not None else str(log.meta.get("scene", "scene.xml")), robot)


def write_video(
    log: Log,
    path: str | Path,
    scene: str | Path | None = None,
    width: int = 320,
    height: int = 240,
    fps: float = DEFAULT_FPS,
    progress=None,
) -> Path:
    """Render `log` to an H.264 MP4 at `path`; returns the path.

    scene: the scene the run used (default: the Log's ``meta['scene']``).
    progress: optional callable(frames_done, frames_total).
    """
    import imageio_ffmpeg  # an optional extra at import time only

    if width % 16 or height % 16:
        raise ValueError(f"video size must be a multiple of 16 pixels (H.264 macroblocks), got {width}×{height}")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps!r}")
    model = _model(log, scene)
    data = mujoco.MjData(model)
    replay = Replayer(model)
    qpos = replay.qpos(log)
    rows, video_fps = frame_rows(log, fps)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with OffscreenRenderer(model, width, height) as r:
        writer = imageio_ffmpeg.write_frames(
            str(path), (width, height), fps=video_fps, codec="libx264", pix_fmt_out="yuv420p", quality=7,
            macro_block_size=16, ffmpeg_log_level="error",
        )  # fmt: skip
        writer.send(None)  # start ffmpeg
        try:
            for i, row in enumerate(rows):
                replay.pose(data, qpos[row])
                writer.send(r.render(data, overlay_text(log, int(row))))
                if progress is not None:
                    progress(i + 1, len(rows))
        finally:
            writer.close()
    return path


def write_strip(log: Log, path: str | Path, scene: str | Path | None = None, frames: int = 6, width: int = 320, height: int = 240) -> Path:
    """A PNG of `frames` renderings side by side at evenly spaced times of the run; returns the path."""
    from matplotlib.image import imsave

    model = _model(log, scene)
    data = mujoco.MjData(model)
    replay = Replayer(model)
    qpos = replay.qpos(log)
    rows = np.linspace(0, len(log) - 1, frames).round().astype(int)
    with OffscreenRenderer(model, width, height) as r:
        images = []
        for row in rows:
            replay.pose(data, qpos[row])
            images.append(r.render(data, overlay_text(log, int(row))))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imsave(path, np.concatenate(images, axis=1))
    return path
