"""Fixtures for the LQR design tests; warnings are errors here (issue 4)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def pytest_configure(config):
    config.addinivalue_line("filterwarnings", "error")


@pytest.fixture(scope="session")
def robot():
    from lqr_design.params import MjcfRobot
    from lqr_design.pipeline import DEFAULT_MODEL

    return MjcfRobot(DEFAULT_MODEL)


@pytest.fixture(scope="session")
def design():
    from lqr_design import run_design

    return run_design()
