"""Fixtures shared by every test layer."""

from __future__ import annotations

import pytest

from tests.support import REPO_ROOT, run_cli  # noqa: F401  (re-exported for old imports)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    """No test reads or writes the user's real settings folder."""
    monkeypatch.setenv("STEWART_GUI_CONFIG_DIR", str(tmp_path / "config"))


def pytest_addoption(parser):
    # Opt-in real-hardware tests (tests marked `hardware`): --serial-port=/dev/ttyACM0
    parser.addoption(
        "--serial-port",
        default=None,
        help="serial port of a real servo board for the `hardware` tests",
    )
    parser.addoption(
        "--board-kind",
        default="firmware",
        help="kind of that board: firmware, maestro or ssc32 (default firmware)",
    )
