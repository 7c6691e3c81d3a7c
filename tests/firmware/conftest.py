"""Builds the firmware's host programs once per session (g++ with ASan + UBSan) and starts
virtual boards on pseudo-terminals."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


@pytest.fixture(scope="session")
def firmware_build(tmp_path_factory) -> Path:
    """Directory holding core_test, harness, fuzz and virtual_board, built for this session."""
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++ and make are needed to build the firmware's host programs")
    if not sys.platform.startswith("linux"):
        pytest.skip("the host build (ptys, sanitizers) is set up for Linux")
    out = tmp_path_factory.mktemp("firmware-build")
    result = subprocess.run(
        ["make", "-j2", f"BUILD_DIR={out}"],
        cwd=FIRMWARE,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if result.returncode != 0:
        pytest.fail("firmware host build failed:\n" + result.stdout + result.stderr)
    return out


class VirtualBoard:
    """One virtual_board process: the real firmware core behind a pty."""

    def __init__(self, exe: Path, link: Path, *args: str) -> None:
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0")
        self.proc = subprocess.Popen(
            [str(exe), "--link", str(link), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.pts = self.proc.stdout.readline().strip()
        if not self.pts:
            raise RuntimeError("virtual_board did not start: " + self.proc.stderr.read())
        self.link = link

    def stop(self) -> str:
        """Terminate it; returns its stderr (sanitizer reports would be there)."""
        if self.proc.poll() is None:
            self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        return err


@pytest.fixture
def start_virtual_board(firmware_build, tmp_path):
    """start(*args) -> VirtualBoard whose port is ``board.link`` (a stable symlink)."""
    started: list[VirtualBoard] = []
    link = tmp_path / "ttyVIRTUAL0"

    def start(*args: str) -> VirtualBoard:
        vb = VirtualBoard(firmware_build / "virtual_board", link, *args)
        started.append(vb)
        return vb

    yield start
    for vb in started:
        err = vb.stop()
        assert "ERROR: AddressSanitizer" not in err and "runtime error" not in err, err
