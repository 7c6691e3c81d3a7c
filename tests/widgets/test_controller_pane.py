"""Choosing controllers: presets, saved files, and bad files refused with nothing changed."""

from __future__ import annotations

import json

import pytest

from stewart_gui.core.fuzzy.edits import MoveVertex


@pytest.fixture
def pane(window):
    return window.panes["dock_controller"]


@pytest.mark.parametrize(
    "content, words",
    [
        ("{ not json", "not valid JSON"),
        ("UNKNOWN_TERM", "NOPE"),
        (
            '{"schema_version": 1, "name": "empty", "inputs": [], "outputs": [], "rules": []}',
            "no inputs",
        ),
        ("", "JSON"),
    ],
)
def test_a_bad_rule_file_is_refused_and_nothing_changes(pane, tmp_path, content, words):
    before_rules = pane.editor.ruleset.to_dict()
    before_settings = pane.session.settings.to_dict()
    if content == "UNKNOWN_TERM":  # a valid file whose first rule names a term that isn't there
        from stewart_gui.core.fuzzy.presets import load_preset

        data = load_preset("fuzzy-pd").to_dict()
        data["rules"][0]["if"][0]["term"] = "NOPE"
        content = json.dumps(data)
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert not pane.choose(str(bad))
    assert "Not loaded" in pane.message.text() and words in pane.message.text()
    assert pane.editor.ruleset.to_dict() == before_rules
    assert pane.session.ruleset.to_dict() == before_rules
    assert pane.session.settings.to_dict() == before_settings
    assert pane.combo.currentData() == "fuzzy-pd"


def test_saved_rule_set_round_trips_through_the_pane(pane, tmp_path):
    pane.editor.apply(MoveVertex("roll", "PC", 1, 0.5))
    path = tmp_path / "mine.json"
    assert pane.save(path)
    assert json.loads(path.read_text())["name"] == "Fuzzy PD"
    assert pane.choose("fuzzy2")
    assert pane.editor.ruleset.name == "Fuzzy 2"
    assert pane.choose(str(path))
    assert pane.editor.ruleset.variable("roll").term("PC").params[1] == pytest.approx(0.5)
    assert pane.combo.currentText() == "mine.json"
    assert pane.session.settings.controller == str(path)


def test_an_edit_is_kept_in_the_settings_and_survives_a_restart(qtbot, pane, config_dir):
    from stewart_gui.app import build_window

    pane.editor.apply(MoveVertex("roll", "PC", 1, 0.7))
    window = pane.window()
    window.close()
    again = build_window(str(config_dir))
    qtbot.addWidget(again)
    editor = again.panes["dock_controller"].editor
    assert editor.ruleset.variable("roll").term("PC").params[1] == pytest.approx(0.7)
    again.close()


@pytest.mark.loop_in_process  # the loop's controller object
def test_pid_shows_its_gains_and_they_reach_the_controller(pane):
    assert pane.choose("pid")
    assert pane.session.ruleset is None
    assert pane.stack.currentWidget() is pane.pid_note
    pane.pid_spins["kp"].setValue(0.05)
    assert pane.session.settings.pid_gains["kp"] == pytest.approx(0.05)
    assert pane.session.loop.controller.kp == pytest.approx(0.05)


def test_fis_export_and_import_round_trip(pane, tmp_path):
    from stewart_gui.core.fuzzy import compile_ruleset

    pane.editor.apply(MoveVertex("roll", "PC", 1, 0.8))
    path = tmp_path / "mine.fis"
    assert pane.export_fis(path)
    assert "[System]" in path.read_text()
    exported = compile_ruleset(pane.editor.ruleset)
    assert pane.choose("fuzzy1")
    assert pane.choose(str(path))
    imported = compile_ruleset(pane.editor.ruleset)
    # A .fis is evaluated with MATLAB's sampled sets: the same answer to 1e-3 of the output's
    # span (the project's equivalence bound between the two semantics).
    span = 10.0
    for x, dx in ((0, 0), (40, -100), (-90, 250)):
        assert imported.evaluate({"x": x, "dx": dx})["roll"] == pytest.approx(
            exported.evaluate({"x": x, "dx": dx})["roll"], abs=1e-3 * span
        )


def test_the_shipped_tuned_preset_is_offered(pane):
    assert pane.combo.findData("tuned-pd") >= 0
    assert pane.choose("tuned-pd")
    assert pane.session.settings.controller == "tuned-pd"
    assert pane.editor.ruleset.inputs


def _edit_a_vertex(pane):
    rs = pane.editor.ruleset
    variable = rs.inputs[0]
    term = variable.terms[len(variable.terms) // 2]
    lo, hi = variable.range
    x = term.params[1] + (hi - lo) * 0.02
    assert pane.editor.apply(MoveVertex(variable.name, term.name, 1, x))
    return pane.editor.ruleset.to_dict()


def test_re_picking_the_controller_in_use_keeps_the_edits_and_undo(pane):
    edited = _edit_a_vertex(pane)
    assert pane.choose(pane.session.settings.controller)  # the same preset, picked again
    assert pane.editor.ruleset.to_dict() == edited
    assert pane.session.ruleset.to_dict() == edited
    assert pane.editor.undo_stack.canUndo()
    assert pane.session.settings.ruleset_json  # the edit is still what gets saved


def test_switching_away_from_edits_is_undoable(pane):
    edited = _edit_a_vertex(pane)
    assert pane.choose("fuzzy2")
    assert pane.session.ruleset.name == "Fuzzy 2"
    assert "Undo" in pane.message.text()
    pane.editor.undo()  # the switch
    assert pane.session.settings.controller == "fuzzy-pd"
    assert pane.session.ruleset.to_dict() == edited
    assert pane.editor.ruleset.to_dict() == edited
    assert pane.combo.currentData() == "fuzzy-pd"
    pane.editor.redo()
    assert pane.session.ruleset.name == "Fuzzy 2"
    pane.editor.undo()
    pane.editor.undo()  # and then the edit itself
    assert pane.session.ruleset.to_dict() != edited


def test_switching_to_pid_from_edits_can_be_undone_on_the_pid_page(pane):
    edited = _edit_a_vertex(pane)
    assert pane.choose("pid")
    assert pane.stack.currentWidget() is pane.pid_note
    from PySide6.QtWidgets import QPushButton

    undo = pane.pid_note.findChild(QPushButton, "button_pid_undo")
    assert undo.isEnabled()
    undo.click()
    assert pane.session.ruleset.to_dict() == edited
    assert pane.stack.currentWidget() is pane.editor


@pytest.mark.loop_in_process  # the loop's controller object
def test_exporting_tuned_pd_to_fis_writes_its_compensation_beside_it(pane, tmp_path):
    from stewart_gui.core.control import CompensatedController

    assert pane.choose("tuned-pd")
    path = tmp_path / "tuned.fis"
    assert pane.export_fis(path)
    assert (tmp_path / "tuned.control.toml").is_file()
    assert "tuned.control.toml" in pane.message.text()
    assert pane.choose("fuzzy1")
    assert pane.choose(str(path))  # back in: the same controller, compensation and all
    assert isinstance(pane.session.loop.controller, CompensatedController)
