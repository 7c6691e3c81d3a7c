"""The board tests' platform-specific paths, each exercised on this machine with the platform
faked: the pty helpers import and skip cleanly without POSIX terminals (as on Windows)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.core.boards import conftest
from tests.support import REPO_ROOT


def test_board_conftest_imports_without_posix_terminal_modules():
    # As on Windows: no tty/termios/pty; collecting the folder must not fail.
    code = (
        "import sys, pytest; sys.platform = 'win32'; "
        "sys.modules.update(tty=None, termios=None, pty=None); "
        "import tests.core.boards.conftest as c; print(c.HAS_PTY)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_pty_tests_skip_with_a_reason_where_there_are_no_ptys(monkeypatch):
    monkeypatch.setattr(conftest, "HAS_PTY", False)
    with pytest.raises(pytest.skip.Exception, match="POSIX pseudo-terminal"):
        conftest.require_pty()


def test_pty_tests_run_where_there_are_ptys(monkeypatch):
    monkeypatch.setattr(conftest, "HAS_PTY", True)
    assert conftest.require_pty() is None
