"""The foundation's subcommands: ik, workspace, sizing."""

from __future__ import annotations

import json

import numpy as np

from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.kinematics import inverse_kinematics
from tests.support import run_cli


def test_ik_json_matches_the_library():
    result = run_cli("ik", "--roll", "3", "--pitch", "-2", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    expected = inverse_kinematics(PlatformGeometry.default(), Pose(roll=3, pitch=-2))
    assert np.allclose(data["servo_angles_deg"], expected.servo_angles_deg)
    assert data["reachable"] is True and len(data["pulses_us"]) == 6


def test_ik_unreachable_exits_nonzero_with_the_legs():
    result = run_cli("ik", "--z", "80")
    assert result.returncode == 1
    assert "unreachable" in result.stdout and "servo 1: out of reach" in result.stdout


def test_bad_input_gives_one_line_and_status_2(tmp_path):
    bad = tmp_path / "g.toml"
    bad.write_text("[base]\nradius_mm = 1\n")
    for args in (
        ["ik", "--geometry", str(bad)],
        ["sizing", "--payload-kg", "0"],
        ["sizing", "--payload-kg", "1", "--servo", "nope"],
        ["ik", "--geometry", "missing.toml"],
    ):
        result = run_cli(*args)
        assert result.returncode == 2, args
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_workspace_and_sizing_print_tables():
    ws = json.loads(run_cli("workspace", "--json").stdout)
    assert ws["roll_deg"] > 5 and ws["pitch_deg"] > 5
    sizing = run_cli("sizing", "--payload-kg", "0.4", "--json")
    data = json.loads(sizing.stdout)
    assert len(data["servos"]) == 6 and data["margin"] > 1


def test_non_finite_values_and_unreachable_heights_are_one_line_errors():
    for args, message in (
        (["ik", "--roll", "nan"], "--roll: must be between -180 and 180 deg, got nan"),
        (["ik", "--pitch", "inf"], "--pitch: must be between -180 and 180 deg, got inf"),
        (["workspace", "--z", "nan"], "--z: must be between -1000 and 1000 mm, got nan"),
        (["workspace", "--z", "1000"], "nothing is reachable at z = 1000 mm"),
    ):
        result = run_cli(*args)
        assert result.returncode == 2, args
        assert message in result.stderr and "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_workspace_refuses_a_height_only_when_the_level_plate_is_out_of_reach():
    geometry = PlatformGeometry.default()
    assert not inverse_kinematics(geometry, Pose(z=1000)).reachable  # why 1000 is refused
    assert run_cli("workspace", "--z", "5", "--directions", "2").returncode == 0


def test_servo_test_help_lists_the_board_kinds_open_board_knows():
    from stewart_gui.core.boards import board_kinds

    result = run_cli("servo-test", "--help")
    assert result.returncode == 0
    assert ("board kind: " + ", ".join(board_kinds())) in " ".join(result.stdout.split())
