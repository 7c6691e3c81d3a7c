"""``stewart-gui fuzzy`` and ``stewart-gui bench fuzzy``, run as a user would, and import cost."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from stewart_gui.core.fuzzy import load_preset
from tests.support import REPO_ROOT, run_cli

TIPPER = Path(__file__).parent / "data" / "tipper.fis"


def test_eval_a_fis_file_prints_matlabs_answer():
    result = run_cli("fuzzy", "eval", str(TIPPER), "service=2", "food=1")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "tip = 7.01688"  # evalfis: 7.0169


def test_convert_preset_to_fis_and_back_keeps_all_but_the_description(tmp_path):
    fis, back = tmp_path / "pd.fis", tmp_path / "pd.json"
    assert run_cli("fuzzy", "convert", "fuzzy-pd", str(fis)).returncode == 0
    assert run_cli("fuzzy", "convert", str(fis), str(back)).returncode == 0
    original = json.loads(load_preset("fuzzy-pd").to_json())
    again = json.loads(back.read_text())
    assert again.pop("description").startswith("Imported from a MATLAB .fis file")
    original.pop("description")
    assert again == original  # binding (gains 1 and 3), semantics, units, defaults included


def test_check_reports_errors_in_one_line_each(tmp_path):
    bad = tmp_path / "bad.fis"
    bad.write_text(TIPPER.read_text().replace("[0 5 10]", "[10 5 0]"))
    result = run_cli("fuzzy", "check", str(bad))
    assert result.returncode == 2
    assert "line 33" in result.stderr and "out of order" in result.stderr
    assert "Traceback" not in result.stderr
    ok = run_cli("fuzzy", "check", "fuzzy-pd")
    assert ok.returncode == 0 and "no problems found" in ok.stdout


def test_bench_fuzzy_quick_prints_both_sides_as_json():
    result = run_cli("bench", "fuzzy", "--quick", "--json", timeout_s=300)
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)["rows"]
    names = [r["name"] for r in rows]
    assert "Fuzzy PD: engine, one inference" in names and "Fuzzy 1: engine, one inference" in names
    assert all(r["reference_us"] > 0 and r["ours_us"] > 0 for r in rows)


def test_engine_and_controllers_import_without_scikit_fuzzy_or_scipy():
    code = (
        "import sys, stewart_gui.core.control, stewart_gui.core.fuzzy; "
        "print(sorted(m for m in ('skfuzzy', 'scipy', 'networkx') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=60
    )
    assert out.stdout.strip() == "[]", out.stderr


def test_check_lists_variables_with_ranges_and_json_says_the_same():
    text = run_cli("fuzzy", "check", str(TIPPER))
    assert text.returncode == 0, text.stderr
    assert "input service in [0, 10]: poor, good, excellent" in text.stdout
    assert "output tip in [0, 30]: cheap, average, generous" in text.stdout
    data = json.loads(run_cli("fuzzy", "check", "sugeno-pd", "--json").stdout)
    assert data["kind"] == "sugeno" and data["rules"] == 25
    assert [(v["name"], v["range"]) for v in data["variables"]] == [
        ("x", [-150.0, 150.0]),
        ("dx", [-600.0, 600.0]),
        ("roll", [-5.0, 5.0]),
    ]


def test_eval_refuses_an_unknown_input_with_the_valid_names():
    result = run_cli("fuzzy", "eval", str(TIPPER), "service=2", "speed=1")
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "no input 'speed' (inputs: service, food)" in result.stderr


def test_eval_json():
    result = run_cli("fuzzy", "eval", str(TIPPER), "service=2", "food=1", "--json")
    data = json.loads(result.stdout)
    assert abs(data["outputs"]["tip"] - 7.0169) < 5e-5 and data["defaulted"] == []


def test_convert_with_binding_options_writes_the_binding_line(tmp_path):
    out = tmp_path / "bound.fis"
    result = run_cli(
        "fuzzy",
        "convert",
        str(TIPPER),
        str(out),
        "--mode",
        "per-axis",
        "--bind",
        "service=error*0.05",
        "--bind",
        "food=rate*0.02",
        "--out",
        "tip=*-0.2",
        "--limit",
        "4",
    )
    assert result.returncode == 0, result.stderr
    from stewart_gui.core.fuzzy import read_fis

    b = read_fis(out).binding
    assert b.inputs["service"].gain == 0.05 and b.inputs["food"].signal == "rate"
    assert b.output_gains == {"tip": -0.2} and b.output_limit_deg == 4.0
    assert "% stewart-gui binding" in out.read_text()


def test_a_bad_binding_option_is_refused_with_the_reason(tmp_path):
    result = run_cli("fuzzy", "check", str(TIPPER), "--bind", "taste=error")
    assert result.returncode != 0 and "no input 'taste' (inputs: service, food)" in result.stderr
    result = run_cli("fuzzy", "check", str(TIPPER), "--mode", "two-axis", "--bind", "food=rate")
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "binding" in result.stderr


def test_check_prints_fis_warnings_in_one_line_each():
    path = Path(__file__).parent / "data" / "quirks" / "repeated_mf_index.fis"
    result = run_cli("fuzzy", "check", str(path))
    assert result.returncode == 0, result.stderr
    assert "warning: [Input1] (line 16): MF lines numbered [1, 2, 2]" in result.stderr
    assert "Traceback" not in result.stderr and "FisWarning" not in result.stderr


def test_a_fis_of_tuned_pd_says_where_its_compensation_went_and_loads_back_the_same(tmp_path):
    from stewart_gui.core.control import (
        BallState,
        CompensatedController,
        Compensation,
        RigFacts,
        compensation_file,
        make_controller,
    )

    fis = tmp_path / "mine.fis"
    result = run_cli("fuzzy", "convert", "tuned-pd", str(fis))
    assert result.returncode == 0, result.stderr
    extra = tmp_path / "mine.control.toml"
    assert "compensation" in result.stdout and str(extra) in result.stdout
    shipped = Compensation.from_toml(compensation_file("tuned-pd"))
    assert Compensation.from_toml(extra) == shipped
    # Back into the app: the .fis comes with the same compensation, and gives the same commands
    # (to the .fis semantics' 1e-3 of the 10° output span).
    original, again = make_controller("tuned-pd"), make_controller(str(fis))
    assert isinstance(again, CompensatedController) and again.compensation == shipped
    for c in (original, again):
        c.set_rig(RigFacts(delay_s=0.117, stamp_lag_s=0.08))
    for i, (x, vx) in enumerate(((60.0, -80.0), (20.0, -30.0), (-4.0, 5.0), (2.0, 1.0))):
        state = BallState(0.05 * i, x, -x / 2, vx, -vx / 2)
        a, b = original.update(state, (0.0, 0.0), 0.05), again.update(state, (0.0, 0.0), 0.05)
        assert b.roll_deg == pytest.approx(a.roll_deg, abs=0.01)
        assert b.pitch_deg == pytest.approx(a.pitch_deg, abs=0.01)
    # A rule set without compensation writes none and says nothing of it.
    plain = run_cli("fuzzy", "convert", "fuzzy-pd", str(tmp_path / "pd.fis"))
    assert "compensation" not in plain.stdout
    assert not (tmp_path / "pd.control.toml").exists()
