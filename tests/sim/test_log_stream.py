"""Logs streamed to disk as a run goes (Arrow IPC): the same rows as a run in memory, decimated or selected on request."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.sim import Log, Simulation
from wheelleg.sim.log import LogStream

pytest.importorskip("pyarrow")


def _sim() -> Simulation:
    sim = Simulation(seed=2)
    sim.set_command(enable=True)
    return sim


def test_a_streamed_run_reads_back_as_the_run_in_memory(tmp_path):
    whole = _sim().run(1.5)
    path = tmp_path / "run.arrow"
    with LogStream(path) as stream:
        assert _sim().run_streamed(1.5, stream, chunk_s=0.4) == len(whole)
    back = Log.load(path)
    assert back.names == whole.names and back.meta == whole.meta
    for name in whole.names:
        np.testing.assert_array_equal(back[name], whole[name], err_msg=name)
        assert back[name].dtype == whole[name].dtype, name


def test_decimation_and_column_selection(tmp_path):
    whole = _sim().run(1.0)
    path = tmp_path / "few.arrow"
    with LogStream(path, every=10, columns=["truth_pos_m", "tel_mode"]) as stream:
        _sim().run_streamed(1.0, stream, chunk_s=0.33)  # chunks that are not multiples of 10 rows
    back = Log.load(path)
    assert set(back.names) == {"time_s", "truth_pos_m", "tel_mode"}
    np.testing.assert_array_equal(back.time_s, whole.time_s[::10])
    np.testing.assert_array_equal(back["truth_pos_m"], whole["truth_pos_m"][::10])
    with pytest.raises(ValueError, match="every"):
        LogStream(tmp_path / "bad.arrow", every=0)
    with pytest.raises(ValueError, match=".arrow"):
        LogStream(tmp_path / "bad.npz")
    with pytest.raises(KeyError, match="no_such"):
        LogStream(tmp_path / "bad2.arrow", columns=["no_such"]).write(whole)
