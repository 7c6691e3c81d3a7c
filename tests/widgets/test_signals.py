"""Ctrl-C and SIGTERM to the running application: the platform levelled, the loop stopped, the
settings and layout saved, exit status 0, no traceback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading

import pytest

from tests.support import REPO_ROOT


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_levels_saves_and_exits_zero(tmp_path, signum):
    config = tmp_path / "config"
    env = {
        **os.environ,
        "QT_QPA_PLATFORM": "offscreen",
        "STEWART_GUI_CONFIG_DIR": str(config),
        "PYTHONPATH": str(REPO_ROOT),
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "stewart_gui", "gui"],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    ready = threading.Event()
    lines: list[str] = []

    def read_stderr():
        for line in proc.stderr:
            lines.append(line)
            if "window open" in line:
                ready.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert ready.wait(120), "".join(lines)
        proc.send_signal(signum)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5)
    errors = "".join(lines)
    assert proc.returncode == 0, errors
    assert "Traceback" not in errors
    assert signal.Signals(signum).name in out and "saving settings" in out
    saved = json.loads((config / "settings.json").read_text())
    assert saved["schema_version"] == 1
    assert (config / "layout.json").exists()
