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
