"""The committed MJCF is what models/generate.py makes from models/params.toml."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from wheelleg import model as wm

REPO_MODELS = Path(__file__).resolve().parents[2] / "models"


def test_committed_xml_is_fresh(tmp_path):
    subprocess.run([sys.executable, str(REPO_MODELS / "generate.py"), str(tmp_path)], check=True, capture_output=True)
    made = sorted(p.name for p in tmp_path.glob("*.xml"))
    assert made == sorted(("wheelleg.xml",) + wm.SCENES)
    for name in made:
        committed = REPO_MODELS / name
        assert committed.is_file(), f"{name} missing: run `python models/generate.py`"
        assert committed.read_text() == (tmp_path / name).read_text(), f"{name} is stale: run `python models/generate.py`"


def test_missing_model_names_the_path(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(FileNotFoundError, match="nope.xml"):
        wm.load(missing)
    with pytest.raises(FileNotFoundError, match="no_such_scene.xml"):
        wm.load("no_such_scene.xml")


def test_default_load_is_the_flat_scene():
    m = wm.load()
    assert m.geom("floor").id >= 0
    assert wm.models_dir().joinpath("params.toml").is_file()
