"""``stewart-gui fuzzy`` and ``stewart-gui bench fuzzy``, run as a user would, and import cost."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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
