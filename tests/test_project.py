"""The project's own promises: packaging, resources, the Qt-free core, the CLI entry point."""

from __future__ import annotations

import subprocess
import sys

from tests.support import REPO_ROOT, run_cli


def test_architecture_contracts_hold_by_import_linter():
    # The core is Qt-free; the widgets reach devices, the loop and experiments via the station.
    lint = subprocess.run(
        [
            sys.executable,
            "-c",
            "from importlinter.cli import lint_imports_command; lint_imports_command()",
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert lint.returncode == 0, lint.stdout + lint.stderr
    assert "2 kept, 0 broken" in lint.stdout


def test_resources_found_from_checkout():
    from stewart_gui.data_files import resources_dir

    assert (resources_dir() / "geometry" / "default.toml").is_file()


def test_cli_help_lists_subcommands():
    result = run_cli("--help")
    assert result.returncode == 0
    for name in ("bench", "gui", "ik", "workspace", "sizing"):
        assert name in result.stdout


def test_gui_options_without_subcommand_go_to_the_gui(monkeypatch):
    from stewart_gui import cli
    from stewart_gui.commands import gui

    seen = []
    monkeypatch.setattr(gui, "run", lambda args: seen.append(args.config) or 0)
    assert cli.main(["--config", "/tmp/cfg"]) == 0
    assert cli.main([]) == 0
    assert seen == ["/tmp/cfg", None]


def _readme_commands() -> list[str]:
    """The indented command lines of the README's set-up section."""
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Set-up on a fresh machine", 1)[1].split("\n## ", 1)[0]
    return [line.strip() for line in section.splitlines() if line.startswith("    ")]


def test_ci_runs_the_readme_test_command_verbatim():
    commands = _readme_commands()
    posix_tests = [c for c in commands if c.startswith("python3 -m venv") and "pytest" in c]
    assert len(posix_tests) == 1, commands
    ci = (REPO_ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert posix_tests[0] in ci


def test_readme_shows_each_shell_and_no_and_and_in_powershell():
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    commands = _readme_commands()
    for needle in ("python3 -m venv", "py -m venv .venv &&", "py -m venv .venv;", "pipx install"):
        assert any(needle in c for c in commands), needle
    powershell = text.split("**Windows, PowerShell**", 1)[1].split("**", 1)[0]
    ps_lines = [line for line in powershell.splitlines() if line.startswith("    ")]
    assert ps_lines and not any("&&" in line for line in ps_lines)
    assert "libxcb-cursor0" in text
    # no bare `python` command on Debian or macOS: the POSIX lines start with python3 or .venv
    for c in commands:
        assert not c.startswith("python "), c


def test_python_310_reads_toml_through_the_backport():
    from stewart_gui.core import toml_compat

    reader = __import__("tomllib" if sys.version_info >= (3, 11) else "tomli")
    assert toml_compat.loads("a = 1") == {"a": 1}
    assert toml_compat.TOMLDecodeError is reader.TOMLDecodeError
    pyproject = (REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert "tomli>=1.1; python_version < '3.11'" in pyproject
    # nothing else reads TOML past the compat module
    for path in (REPO_ROOT / "stewart_gui").rglob("*.py"):
        if path.name != "toml_compat.py":
            assert "import tomllib" not in path.read_text(encoding="utf-8"), path
