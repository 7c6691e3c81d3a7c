"""E-STOP with a file dialog open under a real X server: Xvfb and real X input (xdotool).

Skips cleanly when Xvfb or xdotool is not installed (``apt-get install xvfb xdotool
libxcb-cursor0``; .ci/run installs them). The window runs in a child process on the xcb
platform (this process is offscreen)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).parents[2]


@pytest.fixture
def xvfb_display():
    if not (shutil.which("Xvfb") and shutil.which("xdotool")):
        pytest.skip("needs Xvfb and xdotool (apt-get install xvfb xdotool libxcb-cursor0)")
    for n in range(90, 140):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            break
    else:
        pytest.skip("no free X display number")
    server = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    socket = Path(f"/tmp/.X11-unix/X{n}")
    deadline = time.monotonic() + 15
    while not socket.exists() and server.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    if not socket.exists():
        server.kill()
        pytest.skip(f"Xvfb did not start: {server.stderr.read().decode()[-300:]}")
    yield f":{n}"
    server.terminate()
    try:
        server.wait(5)
    except subprocess.TimeoutExpired:
        server.kill()
        server.wait()


def test_escape_and_the_estop_button_with_a_file_dialog_open_on_x(xvfb_display, tmp_path):
    env = {
        **os.environ,
        "DISPLAY": xvfb_display,
        "QT_QPA_PLATFORM": "xcb",
        "STEWART_GUI_CONFIG_DIR": str(tmp_path / "config"),
        "PYTHONPATH": str(REPO),
    }
    result = subprocess.run(
        [sys.executable, str(REPO / "tests" / "widgets" / "xvfb_estop_child.py")],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    lines = [line for line in result.stdout.splitlines() if line.startswith("{")]
    stderr = result.stderr.lower()
    if not lines and ("could not connect to display" in stderr or "platform plugin" in stderr):
        pytest.skip(f"Qt's xcb platform cannot run here: {result.stderr[-300:]}")
    assert lines, result.stderr[-3000:]
    report = json.loads(lines[-1])
    print("\n" + json.dumps(report, indent=1))
    assert report["platform"] == "xcb" and "error" not in report, report
    assert [g["gesture"] for g in report["gestures"]] == ["Esc"] * 3 + ["click E-STOP"]
    for g in report["gestures"]:
        assert g["dialog_open"] and g["state_before"] == "RUNNING", g
        assert not g["estop_flag_before"] and g["estop_flag_after"], g
        assert g["state_after"] == "E-STOP" and g["ticks_after_estop"] <= 1, g
        # From the real X input event sent (XTEST, as xdotool does) to the loop in E-STOP:
        # 100 ms, unless this machine is so loaded that the GUI takes longer than that to see
        # any key at all (then the E-STOP must add no more than a few ms to a plain key).
        plain = g["ms_plain_key_delivery"]
        allowed = max(100.0, 1.5 * plain[-1] + 10.0) if plain else 100.0
        assert g["ms_gesture_to_estop"] < allowed, g
    assert report["gestures"][0]["dialog_closed_by_gesture"]  # Esc closed the dialog too
    assert result.returncode == 0, result.stderr[-3000:]
