"""The fuzzy editor: dragging a vertex, editing a rule cell, undo, coverage gaps, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.fuzzy.engine import compile_ruleset
from stewart_gui.core.fuzzy.presets import load_preset
from stewart_gui.widgets.fuzzy_editor import GAP_RGBA, FuzzyEditor
from tests.widgets.helpers import drag_handle


def _triangle_centroid(params, lo=-5.0, hi=5.0):
    """Centroid of a triangle (feet a, c; peak b) cut to the output's range [lo, hi]."""
    a, b, c = params
    x = np.linspace(lo, hi, 200_001)
    mu = np.interp(x, [a, b, c], [0.0, 1.0, 0.0], left=0.0, right=0.0)
    return float((x * mu).sum() / mu.sum())


@pytest.fixture
def editor(qtbot):
    changes = []
    ed = FuzzyEditor(ruleset=load_preset("fuzzy-pd"), on_change=changes.append)
    ed.changes = changes
    qtbot.addWidget(ed)
    ed.resize(1100, 800)
    ed.show()
    qtbot.waitExposed(ed)
    return ed


def test_dragging_a_vertex_changes_the_controllers_output(editor, qtbot):
    # At x = 0, dx = 0 only "x Z and dx Z -> roll PC" fires, fully: the output is PC's centroid.
    pc = editor.ruleset.variable("roll").term("PC")
    assert compile_ruleset(editor.ruleset).evaluate({"x": 0, "dx": 0})["roll"] == pytest.approx(
        _triangle_centroid(pc.params), abs=2e-3
    )
    plot = editor.variable_editors["roll"].plot
    drag_handle(qtbot, plot, "PC", 1, 1.0)  # PC's peak from 0 to about +1 deg
    moved = editor.ruleset.variable("roll").term("PC").params
    assert moved[1] == pytest.approx(1.0, abs=0.1)  # where the mouse let go, within a pixel or two
    assert editor.changes, "the running controller was not told"
    live = compile_ruleset(editor.changes[-1]).evaluate({"x": 0, "dx": 0})["roll"]
    assert live == pytest.approx(_triangle_centroid(moved), abs=2e-3)
    editor.set_operating_point({"x": 0, "dx": 0})
    assert editor.outputs["roll"] == pytest.approx(live)


def test_a_drag_the_rule_set_refuses_changes_nothing(editor, qtbot):
    before = editor.ruleset.to_dict()
    # PC's left foot past its peak would put a triangle's parameters out of order.
    plot = editor.variable_editors["roll"].plot
    drag_handle(qtbot, plot, "PC", 0, 2.5)
    assert editor.ruleset.to_dict() == before
    assert "refused" in editor.message.text() or "order" in editor.message.text()
    assert not editor.undo_stack.canUndo()


def test_editing_a_rule_cell_changes_the_surface_and_undo_restores_it(editor):
    centre = 20  # the surface's middle sample (41 x 41): x = 0, dx = 0
    editor.tabs.setCurrentWidget(editor.surface_page)
    before = editor.surface.values.copy()
    ppg = editor.ruleset.variable("roll").term("PPG")
    cell = editor.grid.cellWidget(2, 2)  # x Z, dx Z
    assert cell.currentText() == "PC"
    cell.setCurrentText("PPG")
    cell.activated.emit(cell.currentIndex())
    after = editor.surface.values
    # The one fully firing rule now concludes PPG: the output there is PPG's centroid.
    assert ppg.shape == "triangle"
    assert after[centre, centre] == pytest.approx(_triangle_centroid(ppg.params), abs=2e-3)
    assert after[centre, centre] > before[centre, centre] + 1.0
    editor.undo()
    np.testing.assert_array_equal(editor.surface.values, before)
    assert editor.grid.cellWidget(2, 2).currentText() == "PC"
    editor.redo()
    assert editor.surface.values[centre, centre] == pytest.approx(after[centre, centre])


def test_clearing_a_cell_opens_a_coverage_gap(editor):
    editor.tabs.setCurrentWidget(editor.surface_page)
    assert "every input combination" in editor.gap_label.text()
    editor.grid.set_cell("Z", "Z", "—")
    # Near x = 0, dx = 0 nothing but the removed rule fired at full strength; the
    # neighbours' rules still overlap there, so there is no gap yet ...
    editor.grid.set_cell("Z", "ENP", "—")
    editor.grid.set_cell("Z", "EPP", "—")
    editor.grid.set_cell("ENP", "Z", "—")
    editor.grid.set_cell("EPP", "Z", "—")
    # ... but with all five rules around (Z, Z) gone, (0, 0) fires nothing.
    assert "Coverage gaps" in editor.gap_label.text()
    assert tuple(editor.surface.gaps.image[20, 20]) == GAP_RGBA  # painted at (0, 0)
    editor.set_operating_point({"x": 0, "dx": 0})
    assert "default" in editor.variable_editors["roll"].value_label.text()


def test_removing_a_term_in_use_is_refused(editor):
    before = editor.ruleset.to_dict()
    var = editor.variable_editors["x"]
    var.term_combo.setCurrentText("Z")
    var._on_remove_clicked()
    assert editor.ruleset.to_dict() == before
    assert "used by rule" in editor.message.text()


def test_add_rename_and_reshape_a_term_then_undo_all(editor):
    before = editor.ruleset.to_dict()
    var = editor.variable_editors["dx"]
    assert var.add_term("ZZ", "gaussian")
    assert "ZZ" in editor.ruleset.variable("dx").term_names()
    assert "ZZ" in var.plot.curves
    assert var.rename_term("ZZ", "NEW")
    var.term_combo.setCurrentText("NEW")
    var.shape_combo.setCurrentText("triangle")
    var._on_shape_chosen()
    assert editor.ruleset.variable("dx").term("NEW").shape == "triangle"
    for _ in range(3):
        editor.undo()
    assert editor.ruleset.to_dict() == before


def test_composing_a_rule_with_not_or_and_a_weight(editor):
    composer = editor.composer
    n = len(editor.ruleset.rules)
    combo, neg = composer.inputs["x"]
    combo.setCurrentText("Z")
    neg.setChecked(True)
    composer.inputs["dx"][0].setCurrentText("EPG")
    composer.connective.setCurrentText("or")
    composer.outputs["roll"].setCurrentText("PPG")
    composer.weight.setValue(0.5)
    assert composer.add_rule()
    assert len(editor.ruleset.rules) == n + 1
    assert (
        editor.rule_list.item(n, 0).text()
        == "IF x is not Z OR dx is EPG THEN roll is PPG (weight 0.5)"
    )
    # At x = 0 (Z fully, so NOT Z is 0) and dx = 600 (EPG fully): OR is max(0, 1) = 1,
    # and times the weight, 0.5.
    editor.tabs.setCurrentWidget(editor.rule_list.parentWidget())
    editor.set_operating_point({"x": 0.0, "dx": 600.0})
    assert editor.rule_list.item(n, 2).text() == "1.00 → 0.50"
    editor.rule_list.selectRow(n)
    editor.findChild(type(editor.undo_button), "button_remove_rule").click()
    assert len(editor.ruleset.rules) == n


def test_an_incomplete_rule_is_refused(editor):
    n = len(editor.ruleset.rules)
    assert not editor.composer.add_rule()  # nothing chosen
    assert len(editor.ruleset.rules) == n
    assert "needs" in editor.message.text()
