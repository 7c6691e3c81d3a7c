"""No input breaks the CLI (issue 11, point 6): every number is checked (finite, within sane
bounds) and every output path before any work, unknown names are refused with the valid ones,
a closed pipe ends quietly, and tune keeps its best result on Ctrl-C. Each refusal is one line
on stderr with exit status 2, never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from tests.support import REPO_ROOT, run_cli


def _one_line_refusal(result, *needles: str) -> None:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    for needle in needles:
        assert needle in result.stderr, result.stderr


# The cases listed in issue 11, and their neighbours.
REFUSED = [
    (["sizing", "--payload-kg", "1", "--com", "nan,0,0"], "--com", "got nan"),
    (["sizing", "--payload-kg", "1", "--com-mm", "0,inf,0"], "--com-mm", "got inf"),
    (["sizing", "--payload-kg", "-1"], "--payload-kg", "more than 0"),
    (["sizing", "--payload-kg", "1", "--horn-kg", "-0.1"], "--horn-kg", "between 0 and 10"),
    (["sizing", "--payload-kg", "1", "--rod-kg", "1e9"], "--rod-kg", "between 0 and 10"),
    (["sizing", "--payload-kg", "1", "--plate-mm", "-200"], "--plate-mm", "more than 0"),
    (["sizing", "--payload-kg", "1", "--accel-deg-s2", "nan"], "--accel-deg-s2", "got nan"),
    (["experiment", "--duration", "1e12"], "--duration", "between 0.1 and 3600 s"),
    (["experiment", "--fps", "1e9", "--duration", "0.001"], "must be between"),
    (["experiment", "--latency", "100000"], "--latency", "between 0 and 100"),
    (["experiment", "--latency", "1.5"], "--latency", "whole number"),
    (["experiment", "--size", "-80", "--trajectory", "circle"], "--size", "between 1 and 1000"),
    (["experiment", "--seed", "-1"], "--seed"),
    (["workspace", "--directions", "100000000"], "--directions", "between 1 and 3600"),
    (["workspace", "--directions", "0"], "--directions"),
    (["workspace", "--z", "nan"], "--z", "got nan"),
    (["ik", "--roll", "nan"], "--roll", "got nan"),
    (["ik", "--pitch-deg", "inf"], "--pitch-deg", "got inf"),
    (["ik", "--x-mm", "1e300"], "--x-mm", "between -1000 and 1000 mm"),
    (["track", "frames", "--ball-diameter", "1e9"], "--ball-diameter", "between 1 and 1000 mm"),
    (["track", "frames", "--fps", "0"], "--fps"),
    (["tune", "--maxiter", "0"], "--maxiter", "between 1 and 10000"),
    (["tune", "--duration", "nan"], "--duration", "got nan"),
    (["tune", "--x0", "1,2,3,4,1e300,0.1"], "--x0 values must be more than 0"),
    (["tune", "--x0", "1,2,-3,4,1,0.1"], "--x0 values must be more than 0"),
    (["tune", "--x0", "1,2,3"], "--x0"),
    (["servo-test", "--board", "sim", "--port", "sim://", "--fraction", "2"], "--fraction"),
    (["servo-test", "--board", "sim", "--port", "sim://", "--rate-hz", "1e9"], "--rate-hz"),
]


@pytest.mark.parametrize("case", REFUSED, ids=lambda c: " ".join(c[0]))
def test_bad_numbers_are_refused_in_one_line(case):
    args, *needles = case
    _one_line_refusal(run_cli(*args), *needles)


def test_unknown_names_are_refused_with_the_valid_ones():
    r = run_cli("sizing", "--payload-kg", "1", "--servo", "nope")
    assert r.returncode == 2 and "known: SG90" in r.stderr and "MG996R" in r.stderr
    r = run_cli("bench", "--quick", "nosuchgroup")
    assert r.returncode == 2 and "known:" in r.stderr and "fuzzy" in r.stderr
    r = run_cli("experiment", "--estimator", "magic")
    assert r.returncode == 2 and "'raw', 'lowpass', 'kalman'" in r.stderr
    r = run_cli("servo-test", "--board", "arduino-mega", "--port", "COM3", "--yes")
    assert r.returncode == 2 and "known:" in r.stderr and "firmware" in r.stderr


def test_output_paths_are_checked_before_any_work(tmp_path):
    missing = tmp_path / "no" / "such" / "folder"
    for args, needle in (
        (["experiment", "--duration-s", "3000", "--csv", str(missing / "t.csv")], "no folder"),
        (["experiment", "--duration-s", "3000", "--plot", str(tmp_path)], "must end in .png"),
        (["experiment", "--duration-s", "3000", "--video", str(missing / "v.avi")], "no folder"),
        (["tune", "--maxiter", "10000", "--out", str(missing / "t.json")], "no folder"),
        (["tune", "--maxiter", "10000", "--out", str(tmp_path / "t.txt")], "must end in .json"),
        (["track", str(tmp_path), "--csv", str(tmp_path)], "is a folder"),
    ):
        # An hour of simulation or 10,000 tuning runs would follow: refused in under the
        # run_cli timeout only because nothing starts.
        _one_line_refusal(run_cli(*args, timeout_s=60), needle)


def test_gui_config_must_be_a_folder(tmp_path):
    a_file = tmp_path / "settings.json"
    a_file.write_text("{}")
    _one_line_refusal(run_cli("gui", "--config", str(a_file)), "is a file")
    _one_line_refusal(run_cli("--config", str(a_file)), "is a file")  # no subcommand: the GUI
    _one_line_refusal(run_cli("gui", "--config", str(a_file / "below")), "cannot make a folder")


def test_sizing_lists_servos_without_a_payload():
    r = run_cli("sizing", "--list-servos")
    assert r.returncode == 0 and "MG996R" in r.stdout
    _one_line_refusal(run_cli("sizing"), "--payload-kg")


def test_ik_shows_no_pulse_for_a_servo_with_no_solution():
    import json

    text = run_cli("ik", "--roll-deg", "-25")
    assert text.returncode == 1
    data = json.loads(run_cli("ik", "--roll-deg", "-25", "--json").stdout)
    unsolved = [s for s in data["servos"] if not s["solved"]]
    assert unsolved, "-25 deg roll is out of this platform's reach"
    for s in unsolved:
        assert s["pulse_us"] is None and data["pulses_us"][s["servo"] - 1] is None
        row = next(
            line for line in text.stdout.splitlines() if line.split()[:1] == [str(s["servo"])]
        )
        assert "no pulse" in row and "1500" not in row
    for s in data["servos"]:
        if s["solved"]:
            assert 500 <= s["pulse_us"] <= 2500


def test_workspace_reports_both_directions_of_each_axis():
    import json

    data = json.loads(run_cli("workspace", "--json").stdout)
    roll, pitch = data["axes"]["roll"], data["axes"]["pitch"]
    # This platform tilts further to +roll than to -roll (its legs are not symmetric about y).
    assert roll["positive_deg"] > roll["negative_deg"] + 5
    assert data["roll_deg"] == min(roll["positive_deg"], roll["negative_deg"])
    by = {round(d["direction_deg"]): d["max_tilt_deg"] for d in data["by_direction"]}
    assert by[0] == pytest.approx(roll["positive_deg"], abs=1e-3)
    assert by[180] == pytest.approx(roll["negative_deg"], abs=1e-3)
    assert by[90] == pytest.approx(pitch["positive_deg"], abs=1e-3)
    text = run_cli("workspace").stdout
    assert f"{-roll['negative_deg']:+.2f} to {roll['positive_deg']:+.2f}" in text


def _reader_closes_after(args: list[str], lines: int) -> subprocess.CompletedProcess:
    """Run the CLI into a pipe whose reader stops after ``lines`` lines (``| head -2``)."""
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "stewart_gui", *args],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    for _ in range(lines):
        proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    return subprocess.CompletedProcess(args, proc.wait(timeout=120), "", err)


def test_a_closed_pipe_ends_quietly():
    # 3600 lines: far more than a pipe's buffer, so the writer meets the closed end.
    r = _reader_closes_after(["workspace", "--directions", "3600"], 2)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_track_into_head_ends_quietly(tmp_path):
    rng = np.random.default_rng(0)
    for i in range(400):  # ~100 bytes a line: 40 kB of output
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), rng.integers(0, 255, (24, 32, 3), np.uint8))
    r = _reader_closes_after(["track", str(tmp_path), "--hsv", "0,100,100,10,255,255"], 2)
    assert r.returncode == 0 and "Traceback" not in r.stderr and "Error" not in r.stderr


def test_a_failing_compiler_is_a_reported_group_not_a_traceback(tmp_path):
    folder = tmp_path / "bin"
    folder.mkdir()
    for tool in ("g++", "c++", "gcc", "cc"):
        (folder / tool).write_text("#!/bin/sh\necho 'fatal error: broken toolchain' >&2\nexit 1\n")
        (folder / tool).chmod(0o755)
    env = dict(os.environ, PATH=str(folder) + os.pathsep + os.environ.get("PATH", ""))
    r = run_cli("bench", "--quick", "board", env=env)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "board    FAILED:" in r.stdout


def test_tune_interrupted_keeps_the_best_so_far(tmp_path, monkeypatch, capsys):
    """Ctrl-C arrives during the third evaluation of a real tuning run: the best of the first
    two is saved and reported, exit status 130."""
    from stewart_gui import cli
    from stewart_gui.core import tuning

    real_tune = tuning.tune_controller
    costs: list[float] = []

    def tune_until_ctrl_c(*args, progress=None, **kwargs):
        def hook(n, params, cost, best):
            costs.append(cost)
            progress(n, params, cost, best)
            if len(costs) == 2:
                raise KeyboardInterrupt  # as SIGINT would, between two evaluations

        return real_tune(*args, progress=hook, **kwargs)

    monkeypatch.setattr(tuning, "tune_controller", tune_until_ctrl_c)
    out = tmp_path / "best.json"
    status = cli.main(
        [
            "tune",
            "--rig",
            "ideal",
            "--rigs",
            "1",
            "--workers",
            "1",
            "--duration-s",
            "1",
            "--maxiter",
            "50",
            "--out",
            str(out),
            "--json",
        ]
    )
    captured = capsys.readouterr()
    assert status == 130
    import json

    result = json.loads(captured.out)
    assert result["stopped"] is True and result["evaluations"] == 2
    assert result["cost"] == pytest.approx(min(costs))
    saved = json.loads(out.read_text())
    assert "stopped early" in saved["description"]
    assert f"wrote {out}" in captured.err
