"""Pictures and recordings of a run: the plot's panels, the MP4, the rerun recording, the replayed poses."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wheelleg import plots
from wheelleg.replay import Replayer
from wheelleg.sim import Log, Simulation


@pytest.fixture(scope="module")
def stand_up():
    """0.5 s of the stand-up from lying, and the true qpos at 0.1 s intervals."""
    sim = Simulation("scene.xml", plant="ideal", noise=False)
    sim.reset("lying")
    sim.set_command(enable=True)
    logs, qpos = [], []
    for _ in range(5):
        qpos.append(sim.data.qpos.copy())
        logs.append(sim.run(0.1))
    return Log.concat(logs), np.array(qpos), sim.model


def test_plot_has_the_panels_and_the_data(stand_up, tmp_path):
    log = stand_up[0]
    fig = plots.plot_log(log, "stand-up")
    titles = [ax.get_title(loc="left") for ax in fig.axes if ax.get_title(loc="left")]
    assert titles == list(plots.PANELS)
    pitch = fig.axes[0].lines[0].get_ydata()
    np.testing.assert_allclose(pitch, np.degrees(log["truth_phi_rad"]))
    torque = fig.axes[5]
    limits = sorted({line.get_ydata()[0] for line in torque.lines if line.get_linestyle() in (":", "-.")})
    assert limits == [-12.0, -6.0, 6.0, 12.0]  # CyberGear and M3508 peaks, N·m
    mode_ticks = [t.get_text() for t in fig.axes[7].get_yticklabels()]
    assert mode_ticks[:3] == ["Disabled", "StandUp", "Balance"]
    path = plots.save_plot(log, tmp_path / "p.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_replayed_poses_match_the_simulation(stand_up):
    log, truth, model = stand_up
    q = Replayer(model).qpos(log)
    rows = [0, 50, 100, 150, 200]  # 0.1 s apart at 500 Hz
    err = np.abs(q[rows] - truth)
    assert err[:, :7].max() < 1e-12  # base: the truth itself
    assert err.max() < 1e-3  # hips from 16-bit encoders, knees from the five-bar (rad)


def test_video_is_a_valid_mp4_at_real_time(stand_up, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg is not installed")
    from wheelleg.video import RenderUnavailable, frame_rows, write_video

    log = stand_up[0]
    try:
        path = write_video(log, tmp_path / "v.mp4", scene="scene.xml")
    except RenderUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    rows, fps = frame_rows(log)
    assert len(rows) == math.ceil(250 / 17) and fps == pytest.approx(500 / 17)
    assert path.read_bytes()[4:8] == b"ftyp"
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == len(rows) and seconds == pytest.approx(0.5, abs=0.05)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == (320, 240)
    first = np.frombuffer(next(reader), dtype=np.uint8)
    reader.close()
    assert first.std() > 10  # a picture, not a blank frame


def test_rerun_recording(stand_up, tmp_path):
    try:
        import rerun  # noqa: F401
    except ImportError:
        pytest.skip("rerun-sdk is not installed (optional extra wheelleg[rerun])")
    from wheelleg.rerun_log import write_rrd

    log, _, model = stand_up
    path = write_rrd(log, tmp_path / "r.rrd", scene="scene.xml")
    blob = path.read_bytes()
    assert blob[:4] == b"RRF2"  # rerun's file magic
    for entity in (b"world/robot/left_wheel", b"world/robot/right_wheel", b"plots/pitch_deg/truth", b"plots/support_n/estimate_left"):
        assert entity in blob, entity
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "left_wheel") >= 0
