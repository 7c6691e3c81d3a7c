"""A non-editable install finds its resources and runs from another folder."""

from __future__ import annotations

import json
import os
import site
import subprocess
import venv
from pathlib import Path

import pytest

from tests.support import REPO_ROOT


@pytest.mark.slow
def test_wheel_install_runs_ik_from_another_folder(tmp_path):
    env_dir = tmp_path / "venv"
    # The dependencies (and pip, and a setuptools with bdist_wheel) come from the environment
    # running the tests -- the active venv, not the base interpreter that
    # system_site_packages=True would inherit -- through a .pth file; the project itself is
    # installed for real (not editable), so its resources must come from inside the package.
    venv.EnvBuilder(system_site_packages=False, with_pip=False).create(env_dir)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / ("python.exe" if os.name == "nt" else "python")
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    ours = [*site.getsitepackages()]
    if site.ENABLE_USER_SITE:
        ours.append(site.getusersitepackages())
    (Path(purelib) / "_test_env_packages.pth").write_text("\n".join(ours) + "\n")
    build = subprocess.run(
        [
            str(py),
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            str(REPO_ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run(
        [str(py), "-c", "import stewart_gui; print(stewart_gui.__file__)"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=env,
    )
    assert str(env_dir) in where.stdout, where.stdout + where.stderr
    exe = bindir / ("stewart-gui.exe" if os.name == "nt" else "stewart-gui")
    result = subprocess.run(
        [str(exe), "ik", "--roll", "3", "--json"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=env,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["reachable"] is True
