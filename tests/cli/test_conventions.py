"""One CLI style (CONTRIBUTING.md, "Command line"): every subcommand's --help has a description
and an example; --json output is one strict JSON document; progress bars only on a terminal;
units in option names; servos numbered 1..6."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys

import pytest

from stewart_gui.cli import build_parser
from tests.support import REPO_ROOT, run_cli


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


SUBCOMMANDS = _subcommands()


def _strict_json(text: str):
    """json.loads that refuses NaN and Infinity (not JSON, though Python writes them)."""

    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_every_subcommand_help_has_a_description_and_an_example(name):
    sub = SUBCOMMANDS[name]
    assert sub.description and len(sub.description.split()) >= 5, name
    text = sub.format_help()
    assert re.search(r"^examples?:\n  stewart-gui\b", text, re.M), text


def test_help_runs_for_every_subcommand_as_a_user_types_it():
    for name in SUBCOMMANDS:
        result = run_cli(name, "--help")
        assert result.returncode == 0 and "usage: stewart-gui" in result.stdout, name


UNIT_METAVARS = {
    "S": "-s",
    "MS": "-ms",
    "MM": "-mm",
    "DEG": "-deg",
    "KG": "-kg",
    "HZ": "-hz",
    "US": "-us",
}


def _actions(parser: argparse.ArgumentParser):
    """Every option of a parser and of its own subcommands (``fuzzy check`` ...)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _actions(sub)
        else:
            yield action


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_units_are_in_the_option_names(name):
    """An option whose value has a unit names it (``--period-s S``, never ``--period S``)."""
    for action in _actions(SUBCOMMANDS[name]):
        if action.help == argparse.SUPPRESS or not action.option_strings:
            continue  # hidden aliases: the old names, kept working
        unit = UNIT_METAVARS.get(str(action.metavar))
        if unit:
            longest = max(action.option_strings, key=len)
            assert longest.endswith(unit), f"{name} {longest} {action.metavar}"


JSON_COMMANDS = [
    ["ik", "--roll-deg", "3", "--json"],
    ["ik", "--roll-deg", "-25", "--json"],  # unreachable: nulls, not NaN
    ["workspace", "--directions", "4", "--json"],
    ["sizing", "--payload-kg", "0.4", "--json"],
    ["sizing", "--list-servos", "--json"],
    ["ports", "--json"],
    ["experiment", "--controller", "pid", "--camera", "ideal", "--duration-s", "1", "--json"],
    [
        "experiment",
        "--controller",
        "pid",
        "--camera",
        "ideal",
        "--duration-s",
        "1",
        "--start",
        "0,0",
        "--json",
    ],
]


@pytest.mark.parametrize("args", JSON_COMMANDS, ids=lambda a: " ".join(a[:3]))
def test_json_output_is_one_strict_json_document(args):
    result = run_cli(*args)
    assert result.returncode in (0, 1), result.stderr  # 1: ik's unreachable pose
    _strict_json(result.stdout)


def test_bench_json_is_strict_even_for_skipped_and_failed_rows(tmp_path):
    # A g++ that fails: the board group reports it instead of a NaN row or a traceback.
    fake = _failing_toolchain(tmp_path)
    env = dict(os.environ, PATH=str(fake) + os.pathsep + os.environ.get("PATH", ""))
    result = run_cli("bench", "--quick", "board", "--json", env=env)
    data = _strict_json(result.stdout)
    assert "Traceback" not in result.stderr
    assert result.returncode == 1 and data["failed"][0]["group"] == "board"


def _failing_toolchain(tmp_path):
    folder = tmp_path / "bin"
    folder.mkdir()
    for tool in ("g++", "c++", "cc", "gcc"):
        script = folder / tool
        script.write_text("#!/bin/sh\necho 'fatal error: broken toolchain' >&2\nexit 1\n")
        script.chmod(0o755)
    return folder


def test_bench_reads_one_way_in_readable_units():
    from stewart_gui.commands.bench import format_speed, format_time

    assert format_time(1406415.46) == "1.41 s"
    assert format_time(0.5) == "500 ns"
    assert format_time(12.34) == "12.3 µs"
    assert format_time(4560.0) == "4.56 ms"
    assert format_time(float("nan")) == "–"
    # reference / ours: 4 = we take a quarter of the reference's time
    assert format_speed(4.0) == "4× faster"
    assert format_speed(0.25) == "4× slower"
    assert format_speed(None) == "–"


def test_no_progress_bar_when_stderr_is_not_a_terminal():
    result = run_cli("workspace", "--directions", "64")
    assert result.returncode == 0 and result.stderr == ""
    runs = run_cli("experiment", "--controller", "pid", "--camera", "ideal", "--duration-s", "1")
    assert runs.returncode == 0
    assert "\r" not in runs.stderr and "run/s" not in runs.stderr and "runs:" not in runs.stderr


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
def test_progress_bar_on_a_terminal():
    import fcntl
    import pty
    import struct
    import subprocess
    import termios

    leader, follower = pty.openpty()
    # a terminal 100 columns wide (a fresh pty is 0x0, where a bar has no room)
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "stewart_gui", "workspace", "--directions", "64"],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=follower,
    )
    os.close(follower)
    seen = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed its end
            break
        if not chunk:
            break
        seen += chunk
    os.close(leader)
    assert proc.wait(timeout=120) == 0
    # the bar's first frame at least (tqdm may skip later frames of a fast run)
    assert b"directions:" in seen and b"/64" in seen


def test_servos_are_numbered_one_to_six():
    text = run_cli("ik", "--roll-deg", "3").stdout
    rows = [line.split()[0] for line in text.splitlines() if re.match(r"\s+\d\s", line)]
    assert rows == ["1", "2", "3", "4", "5", "6"]
    sizing = _strict_json(run_cli("sizing", "--payload-kg", "0.4", "--json").stdout)
    assert [s["servo"] for s in sizing["servos"]] == [1, 2, 3, 4, 5, 6]
    for bad in ("0", "7"):
        r = run_cli("servo-test", "--board", "sim", "--port", "sim://", "--servo", bad, "--yes")
        assert r.returncode == 2 and "between 1 and 6" in r.stderr


def test_files_written_are_named(tmp_path):
    csv, png = tmp_path / "t.csv", tmp_path / "p.png"
    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--camera",
        "ideal",
        "--duration-s",
        "1",
        "--start",
        "0,0",
        "--csv",
        str(csv),
        "--plot",
        str(png),
    )
    assert r.returncode == 0, r.stderr
    assert f"wrote {csv}" in r.stderr and f"wrote {png}" in r.stderr
    assert csv.is_file() and png.is_file()
