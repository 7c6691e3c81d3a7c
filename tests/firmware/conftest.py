"""Builds the firmware's host programs once per session (g++ with ASan + UBSan) and starts
virtual boards on pseudo-terminals; builds the real AVR firmware (avr-gcc + the Arduino core)
and the simavr harness that runs it on an emulated ATmega328P.

A missing toolchain skips those tests on a developer's machine, but fails them under CI
(``CI`` set to anything but "" / "0" / "false"): CI must not pass with the firmware untested."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.firmware.emulated import BACKENDS, BOARDS, FIGURES

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
# The .hex files are build products kept in the (git-ignored) firmware/build/avr, where
# `stewart-gui flash` finds them.
AVR_BUILD = FIRMWARE / "build" / "avr"
AVR_TOOLS = ("avr-gcc", "avr-g++", "avr-objcopy", "avr-size", "avr-gcc-ar", "make")
ARDUINO_CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h")
SIMAVR_HEADER = Path("/usr/include/simavr/sim_avr.h")
APT_HINT = (
    "apt-get install gcc-avr avr-libc binutils-avr arduino-core-avr simavr libsimavr-dev "
    "libsimavrparts1"
)


def pytest_terminal_summary(terminalreporter):
    if FIGURES:
        terminalreporter.section("firmware figures (AVR builds, emulated ATmega328P)")
        for line in FIGURES:
            terminalreporter.write_line(line)


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def need(ok: bool, what: str) -> None:
    """Skip (a developer's machine) or fail (CI) when a toolchain piece is missing."""
    if ok:
        return
    message = f"{what} missing ({APT_HINT})"
    if in_ci():
        pytest.fail("CI must build and emulate the firmware: " + message)
    pytest.skip(message)


def make(*args: str, timeout_s: float = 600) -> subprocess.CompletedProcess:
    result = subprocess.run(
        ["nice", "-n", "10", "make", "-j2", *args],
        cwd=FIRMWARE,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    if result.returncode != 0:
        pytest.fail(f"make {' '.join(args)} failed:\n" + result.stdout[-4000:] + result.stderr)
    return result


@pytest.fixture(scope="session")
def avr_builds() -> Path:
    """firmware/build/avr with <board>-<backend>/stewart_servo.{elf,hex} for every pair."""
    need(sys.platform.startswith("linux"), "a Linux host for the AVR build")
    missing = [t for t in AVR_TOOLS if shutil.which(t) is None]
    need(not missing, "the AVR toolchain (" + ", ".join(missing) + ")")
    need(ARDUINO_CORE.is_file(), f"the Arduino AVR core ({ARDUINO_CORE})")
    for board in BOARDS:
        for backend in BACKENDS:
            make("avr", f"BOARD={board}", f"BACKEND={backend}", f"AVR_BUILD={AVR_BUILD}")
    return AVR_BUILD


@pytest.fixture(scope="session")
def stewart_sim(tmp_path_factory) -> Path:
    """The simavr harness (firmware/sim/stewart_sim.c), built for this session."""
    need(sys.platform.startswith("linux"), "a Linux host for simavr")
    need(shutil.which("cc") is not None, "a C compiler (cc)")
    need(SIMAVR_HEADER.is_file(), "simavr's headers (libsimavr-dev)")
    out = tmp_path_factory.mktemp("simavr-build")
    make("sim", f"BUILD_DIR={out}")
    return out / "stewart_sim"


@pytest.fixture(scope="session")
def firmware_build(tmp_path_factory) -> Path:
    """Directory holding core_test, harness, fuzz and virtual_board, built for this session."""
    need(sys.platform.startswith("linux"), "a Linux host (ptys, sanitizers)")
    need(shutil.which("g++") is not None and shutil.which("make") is not None, "g++ and make")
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
