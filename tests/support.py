"""Helpers for tests in any layer: ``from tests.support import REPO_ROOT, run_cli``.

(Not ``from tests.support import``: several folders have a conftest.py, and which one Python calls
``conftest`` depends on collection order.)
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def run_cli(
    *args: str, cwd: Path | None = None, timeout_s: float = 120, env: dict | None = None, **kwargs
):
    """Run ``python -m stewart_gui ARGS`` from this checkout and return the CompletedProcess
    (``env``: the environment to start from, default this one)."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "stewart_gui", *args],
        cwd=cwd or REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        **kwargs,
    )
