"""Every rule set shipped in resources/presets is a preset, by name, everywhere."""

from __future__ import annotations

import shutil

import pytest

from stewart_gui.core.control import BallState, make_controller
from stewart_gui.core.experiment import controller_factory
from stewart_gui.core.fuzzy import (
    PRESET_NAMES,
    RuleSet,
    compile_ruleset,
    load_preset,
    load_ruleset,
    preset_names,
    presets,
)
from stewart_gui.data_files import resources_dir
from tests.support import run_cli

FOLDER = resources_dir() / "presets"


def test_preset_names_are_the_papers_four_then_every_other_shipped_file():
    stems = sorted(p.stem for p in FOLDER.glob("*.json"))
    names = preset_names()
    assert names[:4] == PRESET_NAMES == ("fuzzy1", "fuzzy2", "fuzzy3", "fuzzy-pd")
    assert sorted(names) == stems and "tuned-pd" in names


@pytest.mark.parametrize("name", preset_names())
def test_every_shipped_preset_loads_valid_and_equals_its_file(name):
    rs = load_preset(name)
    assert rs.errors() == []
    assert (
        load_ruleset(name).to_dict()
        == rs.to_dict()
        == RuleSet.load(FOLDER / f"{name}.json").to_dict()
    )


def test_tuned_preset_is_a_controller_and_an_experiment_spec_by_name():
    file_rs = RuleSet.load(FOLDER / "tuned-pd.json")
    gains = {n: b.gain for n, b in file_rs.binding.inputs.items()}
    state = BallState(0.0, 30.0, -20.0, -60.0, 15.0)
    # what the file's rule set commands, worked out by hand from its binding: per axis,
    # u = f(gain_x * error, gain_dx * velocity); roll = u_y, pitch = -u_x
    ev = compile_ruleset(file_rs)
    u_x = ev.evaluate({"x": gains["x"] * 30.0, "dx": gains["dx"] * -60.0})["roll"]
    u_y = ev.evaluate({"x": gains["x"] * -20.0, "dx": gains["dx"] * 15.0})["roll"]
    for controller in (make_controller("tuned-pd"), controller_factory("tuned-pd")()):
        # the rule set's part (tuned-pd comes wrapped in its latency compensation, issue 14)
        controller = getattr(controller, "inner", controller)
        cmd = controller.update(state, (0.0, 0.0), 0.01)
        assert cmd.pitch_deg == pytest.approx(-u_x, abs=1e-12)
        assert cmd.roll_deg == pytest.approx(u_y, abs=1e-12)


def test_cli_evaluates_the_tuned_preset_by_name():
    result = run_cli("fuzzy", "eval", "tuned-pd", "x=10", "dx=0")
    assert result.returncode == 0, result.stderr
    expected = compile_ruleset(RuleSet.load(FOLDER / "tuned-pd.json")).evaluate({"x": 10, "dx": 0})
    assert result.stdout.strip() == f"roll = {expected['roll']:.6g}"


def test_a_rule_set_dropped_into_the_presets_folder_is_a_preset(tmp_path, monkeypatch):
    (tmp_path / "presets").mkdir()
    for name in ("fuzzy-pd", "fuzzy1"):
        shutil.copy(FOLDER / f"{name}.json", tmp_path / "presets")
    shutil.copy(FOLDER / "fuzzy2.json", tmp_path / "presets" / "my-own.json")
    monkeypatch.setattr(presets, "resources_dir", lambda: tmp_path)
    assert preset_names() == ("fuzzy1", "fuzzy-pd", "my-own")
    assert load_ruleset("my-own").name == "Fuzzy 2"
    assert make_controller("my-own").name == "Fuzzy 2"
    with pytest.raises(
        ValueError, match=r"unknown preset 'fuzzy3' \(known: fuzzy1, fuzzy-pd, my-own\)"
    ):
        load_preset("fuzzy3")
    with pytest.raises(ValueError, match="unknown controller 'tuned-pd'.*my-own"):
        make_controller("tuned-pd")
