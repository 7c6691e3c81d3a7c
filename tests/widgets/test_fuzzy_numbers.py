"""Exact editing in the fuzzy editor: number fields, snap, gains and limit, undo messages and keys,
Sugeno output functions, the binding dialog, one compile per edit through the station."""

from __future__ import annotations

from pathlib import Path

import pytest
from PySide6.QtCore import Qt

from stewart_gui.core.control import FuzzyController
from stewart_gui.core.fuzzy import read_fis, write_fis
from stewart_gui.core.fuzzy.edits import MoveVertex
from stewart_gui.core.fuzzy.engine import Evaluator
from stewart_gui.core.fuzzy.presets import load_preset
from stewart_gui.widgets.fuzzy_editor import FuzzyEditor

DATA = Path(__file__).parents[1] / "core" / "fuzzy" / "data"


def _editor(qtbot, ruleset, **kw) -> FuzzyEditor:
    ed = FuzzyEditor(ruleset=ruleset, **kw)
    qtbot.addWidget(ed)
    ed.resize(1200, 800)
    ed.show()
    qtbot.waitExposed(ed)
    return ed


def _select(ed: FuzzyEditor, variable: str, term: str):
    var = ed.variable_editors[variable]
    var.term_combo.setCurrentText(term)
    var._sync_shape()
    return var


def test_a_parameter_typed_in_its_number_field_is_kept_exactly_and_undone(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    var = _select(ed, "roll", "PC")
    assert [s.value() for s in var.param_spins] == pytest.approx(
        ed.ruleset.variable("roll").term("PC").params
    )
    var.param_spins[1].setValue(0.25)  # the peak b of the triangle
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.25
    assert ed.message.text() == "set roll.PC"
    assert ed.modified_label.text() == "● modified"
    ed.undo()
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.0
    assert ed.message.text() == "Undone: set roll.PC"
    assert ed.modified_label.text() == ""
    ed.redo()
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.25
    assert ed.message.text() == "Redone: set roll.PC"


def test_a_refused_number_puts_the_field_back(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    var = _select(ed, "roll", "PC")
    var.param_spins[1].setValue(4.0)  # past the right foot: out of order
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.0
    assert "out of order" in ed.message.text()
    assert var.param_spins[1].value() == 0.0


def test_a_dragged_vertex_snaps_to_the_step(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    var = ed.variable_editors["x"]
    var.snap_spin.setValue(5.0)
    var.plot.vertex_moved.emit("Z", 1, -3.31893095768375)  # what a mouse release reports
    assert ed.ruleset.variable("x").term("Z").params[1] == -5.0
    var.snap_spin.setValue(0.0)
    var.plot.vertex_moved.emit("Z", 1, 2.125)
    assert ed.ruleset.variable("x").term("Z").params[1] == 2.125


def test_ctrl_z_undoes_while_the_focus_is_in_a_number_field(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    var = _select(ed, "roll", "PC")
    var.param_spins[1].setValue(0.5)
    spin = ed.variable_editors["x"].lo_spin
    spin.setFocus()
    qtbot.waitUntil(spin.hasFocus)
    qtbot.keyClick(spin, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.0
    assert ed.message.text().startswith("Undone: ")
    qtbot.keyClick(
        spin, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier
    )
    assert ed.ruleset.variable("roll").term("PC").params[1] == 0.5


def test_range_and_rule_weight_fields(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    var = ed.variable_editors["roll"]
    var.hi_spin.setValue(5.25)
    assert ed.ruleset.variable("roll").range == (-5.0, 5.25)
    ed.rule_list.cellWidget(3, 1).setValue(0.3125)
    assert ed.ruleset.rules[3].weight == 0.3125


def test_gains_and_output_limit_are_edited_by_number(qtbot):
    ed = _editor(qtbot, load_preset("fuzzy-pd"))
    ed.gain_spins["dx"].setValue(2.5)
    assert ed.ruleset.binding.inputs["dx"].gain == 2.5
    ed.limit_spin.setValue(2.0)
    assert ed.ruleset.binding.output_limit_deg == 2.0
    from stewart_gui.core.control import BallState

    # the ball far off at +y: full positive roll, held at the limit
    cmd = FuzzyController(ed.ruleset).update(BallState(0.0, 0.0, 140.0, 0.0, 0.0), (0, 0), 0.01)
    assert cmd.roll_deg == 2.0
    ed.undo()
    assert ed.ruleset.binding.output_limit_deg is None


def test_a_sugeno_output_is_edited_by_number(qtbot):
    ed = _editor(qtbot, load_preset("sugeno-pd"))
    var = _select(ed, "roll", "PC")
    assert not var.plot.isVisible()
    assert [var.shape_combo.itemText(i) for i in range(var.shape_combo.count())] == [
        "constant",
        "linear",
    ]
    # at x = 0, dx = 0 only the rule (Z, Z) -> PC fires: the output is PC's constant
    var.param_spins[0].setValue(0.75)
    ed.set_operating_point({"x": 0.0, "dx": 0.0})
    assert ed.outputs["roll"] == pytest.approx(0.75, abs=1e-12)
    var.shape_combo.setCurrentText("linear")
    var._on_shape_chosen()
    assert ed.ruleset.variable("roll").term("PC").shape == "linear"
    a1, _a2, c = var.param_spins
    a1.setValue(0.01)
    c.setValue(0.5)
    ed.set_operating_point({"x": 10.0, "dx": 0.0})  # Z still dominant but EPP fires too
    rs = ed.ruleset
    assert rs.variable("roll").term("PC").params == [0.01, 0.0, 0.5]
    ed.set_operating_point({"x": 0.0, "dx": 0.0})
    assert ed.outputs["roll"] == pytest.approx(0.5, abs=1e-12)  # 0.01 * 0 + 0 * 0 + 0.5


def test_binding_dialog_maps_a_foreign_system_and_fis_keeps_it(qtbot, tmp_path):
    ed = _editor(qtbot, read_fis(DATA / "tipper.fis"))
    dialog = ed.open_binding_dialog()
    qtbot.addWidget(dialog)
    assert dialog.mode.currentData() == "per-axis"
    dialog.choose_source("service", "error", None)
    dialog.input_gains["service"].setValue(0.05)
    dialog.choose_source("food", "rate", None)
    dialog.input_gains["food"].setValue(0.02)
    dialog.output_gains["tip"].setValue(-0.2)
    dialog.limit.setValue(4.0)
    dialog.accept()
    b = ed.ruleset.binding
    assert b.mode == "per-axis"
    assert (b.inputs["service"].signal, b.inputs["service"].gain) == ("error", 0.05)
    assert (b.inputs["food"].signal, b.inputs["food"].gain) == ("rate", 0.02)
    assert b.output_gains == {"tip": -0.2} and b.output_limit_deg == 4.0
    path = tmp_path / "tipper.fis"
    write_fis(ed.ruleset, path)
    assert "% stewart-gui binding" in path.read_text()
    assert read_fis(path).binding == b
    ed.undo()
    assert ed.ruleset.binding is None


def test_binding_dialog_two_axis_and_a_refused_binding(qtbot):
    ed = _editor(qtbot, read_fis(DATA / "sugeno" / "first_order.fis"))
    dialog = ed.open_binding_dialog()
    qtbot.addWidget(dialog)
    dialog.mode.setCurrentIndex(dialog.mode.findData("two-axis"))
    dialog.choose_source("x", "error", "x")
    dialog.choose_source("dx", "rate", "x")
    dialog.output_combos["roll"].setCurrentText("roll")
    dialog.output_combos["pitch"].setCurrentText("roll")  # both to roll: refused
    dialog.accept()
    assert "Not bound" in dialog.note.text() and dialog.isVisible()
    assert ed.ruleset.binding is None
    dialog.output_combos["pitch"].setCurrentText("pitch")
    dialog.accept()
    b = ed.ruleset.binding
    assert b.outputs == {"roll": "roll", "pitch": "pitch"}
    assert (b.inputs["dx"].signal, b.inputs["dx"].axis) == ("rate", "x")


def test_one_compile_per_edit_through_the_station(qtbot):
    from stewart_gui.core.station import Station
    from stewart_gui.settings import Settings

    station = Station(Settings())
    try:
        ed = _editor(
            qtbot,
            station.ruleset,
            apply_edit=station.apply_edit,
            current=lambda: station.ruleset,
        )
        built = Evaluator.built
        assert ed.apply(MoveVertex("roll", "PC", 1, 0.375))
        assert Evaluator.built - built == 1  # the station's controller and the editor share it
        assert station.ruleset.variable("roll").term("PC").params[1] == 0.375
        assert ed.ruleset is station.ruleset
        ed.undo()
        assert station.ruleset.variable("roll").term("PC").params[1] == 0.0
    finally:
        station.shutdown()


def test_a_file_that_is_not_loaded_never_shows_in_the_selector(window, tmp_path):
    pane = window.panes["dock_controller"]
    bad = tmp_path / "broken.fis"
    bad.write_text("[System]\nType='sugeno'\n")
    items = [pane.combo.itemData(i) for i in range(pane.combo.count())]
    assert not pane.choose(str(bad))
    assert pane.combo.currentData() == pane.session.settings.controller
    assert [pane.combo.itemData(i) for i in range(pane.combo.count())] == items
    good = tmp_path / "zero.fis"
    good.write_text((DATA / "sugeno" / "zero_order.fis").read_text())
    assert pane.choose(str(good))  # a Sugeno system as the loop's controller
    assert pane.combo.currentData() == str(good) == pane.session.settings.controller
    assert pane.session.ruleset.is_sugeno


def test_saving_clears_the_modified_mark(window, tmp_path):
    pane = window.panes["dock_controller"]
    assert pane.editor.modified_label.text() == ""
    pane.editor.apply(MoveVertex("roll", "PC", 1, 0.5))
    assert pane.editor.modified_label.text() == "● modified"
    assert pane.save(tmp_path / "mine.json")
    assert pane.editor.modified_label.text() == ""


def test_a_fis_read_with_a_warning_says_so_when_loaded(window):
    pane = window.panes["dock_controller"]
    assert pane.choose(str(DATA / "quirks" / "repeated_mf_index.fis"))
    assert "note:" in pane.message.text() and "in the order they come" in pane.message.text()


def test_typing_one_parameter_keeps_the_others_exact(qtbot):
    rs = load_preset("fuzzy-pd")
    rs.set_params("x", "Z", [-60.123456789, 0.0, 60.0])
    ed = _editor(qtbot, rs)
    var = _select(ed, "x", "Z")
    var.param_spins[1].setValue(1.5)
    assert ed.ruleset.variable("x").term("Z").params == [-60.123456789, 1.5, 60.0]


def test_the_rule_viewer_shows_each_sugeno_rules_output_value(qtbot):
    ed = _editor(qtbot, load_preset("sugeno-pd"))
    ed.tabs.setCurrentWidget(ed.rule_list.parentWidget())
    from stewart_gui.widgets.style import on_screen

    qtbot.waitUntil(lambda: on_screen(ed.rule_list))  # the viewer draws only what is seen
    ed.set_operating_point({"x": 60.0, "dx": 0.0})  # only (EPP, Z) fires: PPP, 5/3 deg
    texts = [ed.rule_list.item(i, 2).text() for i in range(ed.rule_list.rowCount())]
    fired = [t for t in texts if t.startswith("1.00")]
    assert fired == ["1.00 · roll +1.67"]
    assert ed.outputs["roll"] == pytest.approx(5.0 / 3.0, abs=1e-12)
