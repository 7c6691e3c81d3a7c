"""The graphical fuzzy editor: membership plots, rule grid, rule viewer, control surface, undo.

Every gesture becomes an edit command (:mod:`stewart_gui.core.fuzzy.edits`), applied once
through ``apply_edit`` (the station: it applies it, compiles once and swaps the controller) or,
without one, to the editor's own rule set. A refused edit shows its reason and changes nothing.
Each accepted edit is one step on a QUndoStack: undo applies the edit's inverse, redo the
inverse's inverse ("Undone: …" / "Redone: …"); Ctrl+Z / Ctrl+Shift+Z work wherever the focus
is in the editor, number fields included.

Exact numbers: each term's parameters have number fields beside its plot (a Sugeno output's
constant or linear coefficients are edited only by number), dragged vertices can snap to a step,
the range, rule weights and the controller's gains and output limit are number fields too.

The operating point (the inputs the controller sees now) comes from the loop while it runs, or
from a click on the control surface; the rule viewer shows each rule's firing strength there
and the output plot shows the aggregated output set and the crisp value.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QEvent, QObject, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QKeySequence, QUndoCommand, QUndoStack
from PySide6.QtWidgets import (
    QApplication,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QInputDialog,
    QLabel,
    QPushButton,
    QScrollArea,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets.membership_plot import MembershipPlot
from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen

#: The variables' column beside the rules is at least this wide (else they go above the rules).
VARIABLES_MIN_PX = 280

NO_TERM = "—"
SURFACE_POINTS = 41
#: "no rule fires" on the surface: a dark grey, apart from the colour map's red (positive
#: output, e.g. positive roll) and blue (negative)
GAP_RGBA = (60, 60, 60, 190)
PARAM_LIMIT = 1e12


class _EditStep(QUndoCommand):
    """One accepted edit on the undo stack: undo applies its inverse, redo the inverse's."""

    def __init__(self, editor: FuzzyEditor, edit) -> None:
        super().__init__(edit.description)
        self._editor, self._done_edit, self._undone = editor, edit, None
        self._first = True  # pushed after the edit was applied: the first redo() is a no-op

    def redo(self) -> None:
        if self._first:
            self._first = False
            return
        again = self._undone.inverse()
        if self._editor._run(again, f"Redone: {self.text()}"):
            self._done_edit = again

    def undo(self) -> None:
        back = self._done_edit.inverse()
        if self._editor._run(back, f"Undone: {self.text()}"):
            self._undone = back


class _UndoKeys(QObject):
    """Lets Ctrl+Z / Ctrl+Shift+Z reach the editor's undo stack from any widget inside it:
    spin boxes and line edits would otherwise take the keys for their own text undo."""

    def __init__(self, editor: FuzzyEditor) -> None:
        super().__init__(editor)
        self._editor = editor

    def eventFilter(self, obj, event) -> bool:
        if (
            event.type() == QEvent.Type.ShortcutOverride
            and isinstance(obj, QWidget)
            and self._editor.isAncestorOf(obj)
        ):
            pressed = QKeySequence(event.keyCombination())
            if any(
                pressed.matches(k) == QKeySequence.SequenceMatch.ExactMatch
                for k in self._editor._undo_redo_keys
            ):
                event.ignore()  # not the text field's: the editor's shortcut takes it
                return True
        return False


def _number_spin(parent: QWidget, name: str, value: float, decimals: int = 6) -> QDoubleSpinBox:
    spin = QDoubleSpinBox(parent)
    spin.setObjectName(name)
    spin.setRange(-PARAM_LIMIT, PARAM_LIMIT)
    spin.setDecimals(decimals)
    spin.setKeyboardTracking(False)
    spin.setValue(value)
    return spin


class VariableEditor(QGroupBox):
    """One variable: its membership plot and the tools for its terms and range."""

    def __init__(self, parent: QWidget | None, *, editor: FuzzyEditor, name: str) -> None:
        super().__init__(parent)
        self.setObjectName(f"variable_{name}")
        self.editor = editor
        self.name = name
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        self.plot = MembershipPlot(self)
        self.plot.setObjectName(f"membership_plot_{name}")
        layout.addWidget(self.plot)
        tools = FlowRow()
        self.term_combo = QComboBox(self)
        self.term_combo.setObjectName(f"combo_term_{name}")
        self.shape_combo = QComboBox(self)
        self.shape_combo.setObjectName(f"combo_shape_{name}")
        self.shape_combo.addItems(self._shape_names())
        buttons = []
        for text, slot in (
            ("Add", self._on_add_clicked),
            ("Remove", self._on_remove_clicked),
            ("Rename", self._on_rename_clicked),
        ):
            b = QPushButton(text, self)
            b.setObjectName(f"button_{text.lower()}_term_{name}")
            b.clicked.connect(slot)
            buttons.append(b)
        self.lo_spin, self.hi_spin = QDoubleSpinBox(self), QDoubleSpinBox(self)
        for spin, end in ((self.lo_spin, "lo"), (self.hi_spin, "hi")):
            spin.setObjectName(f"spin_range_{end}_{name}")
            spin.setRange(-1e6, 1e6)  # widened in refresh() for a variable beyond it
            spin.setDecimals(4)
            spin.setKeyboardTracking(False)
            spin.valueChanged.connect(lambda v, end=end: self._on_range_edited(end, v))
        self.snap_spin = _number_spin(self, f"spin_snap_{name}", 0.0, 4)
        self.snap_spin.setRange(0.0, 1e6)
        self.snap_spin.setToolTip("Dragged vertices land on multiples of this step (0: off)")
        tools.addWidget(QLabel("Term"))
        tools.addWidget(self.term_combo)
        tools.addWidget(self.shape_combo)
        for b in buttons:
            tools.addWidget(b)
        tools.addStretch(1)
        layout.addLayout(tools)
        range_row = FlowRow()
        range_row.addWidget(QLabel("Range"))
        range_row.addWidget(self.lo_spin)
        range_row.addWidget(QLabel("to"))
        range_row.addWidget(self.hi_spin)
        range_row.addWidget(QLabel("Snap"))
        range_row.addWidget(self.snap_spin)
        range_row.addStretch(1)
        self.value_label = QLabel(self)
        self.value_label.setObjectName(f"label_value_{name}")
        range_row.addWidget(self.value_label)
        layout.addLayout(range_row)
        self.params_row = FlowRow()
        layout.addLayout(self.params_row)
        self.param_spins: list[QDoubleSpinBox] = []
        self._params_for: tuple[str, str] | None = None
        self.plot.vertex_moved.connect(self._on_vertex_moved)
        self.plot.term_selected.connect(self._on_term_selected)
        self.term_combo.activated.connect(lambda _i: self._sync_shape())
        self.shape_combo.activated.connect(self._on_shape_chosen)

    @property
    def functions(self) -> bool:
        """True for a Sugeno output: its terms are output functions, edited by number."""
        rs = self.editor.ruleset
        return rs.is_sugeno and not rs.is_input(self.name)

    def _shape_names(self) -> list[str]:
        from stewart_gui.core.fuzzy.shapes import OUTPUT_FUNCTIONS, SHAPES

        return list(OUTPUT_FUNCTIONS) if self.functions else list(SHAPES)

    def _default_params(self, shape: str, lo: float, hi: float) -> list[float]:
        from stewart_gui.core.fuzzy.shapes import SHAPES, default_output_params

        if self.functions:
            return default_output_params(shape, len(self.editor.ruleset.inputs), lo, hi)
        return SHAPES[shape].default_params(lo, hi)

    def _refresh_params(self) -> None:
        """Number fields for the selected term's parameters (named as the shape names them)."""
        from stewart_gui.core.fuzzy.shapes import SHAPES, output_param_names

        name = self.term_combo.currentText()
        t = self.editor.ruleset.variable(self.name).term(name) if name else None
        if (
            t is not None
            and (name, t.shape) == self._params_for
            and len(self.param_spins) == len(t.params)
        ):  # the same fields: new values only (the focus stays where the user is typing)
            for spin, value in zip(self.param_spins, t.params):
                spin.blockSignals(True)
                spin.setValue(float(value))
                spin.setToolTip(f"{spin.toolTip().split(' = ')[0]} = {value!r}")
                spin.blockSignals(False)
            return
        while self.params_row.count():
            item = self.params_row.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self.param_spins = []
        self._params_for = (name, t.shape) if t is not None else None
        if t is None:
            return
        names = (
            output_param_names(t.shape, len(self.editor.ruleset.inputs))
            if self.functions
            else SHAPES[t.shape].param_names
        )
        self.params_row.addWidget(QLabel(f"{name}:"))
        lo, hi = self.editor.ruleset.variable(self.name).range
        reach = max(1e6, 10 * max(abs(lo), abs(hi), *(abs(p) for p in t.params)))
        for i, (pname, value) in enumerate(zip(names, t.params)):
            self.params_row.addWidget(QLabel(pname))
            spin = _number_spin(self, f"spin_param_{self.name}_{i}", float(value))
            spin.setRange(-reach, reach)
            spin.setValue(float(value))
            spin.setToolTip(f"{pname} = {value!r}")
            spin.valueChanged.connect(lambda v, i=i: self._on_param_edited(i, v))
            self.params_row.addWidget(spin)
            self.param_spins.append(spin)
        self.params_row.addStretch(1)

    def _on_param_edited(self, index: int, value: float) -> None:
        """One parameter typed: only it changes (the others keep their exact values, which
        the fields may show rounded)."""
        from stewart_gui.core.fuzzy.edits import SetParams

        term = self.term_combo.currentText()
        if term:
            params = list(self.editor.ruleset.variable(self.name).term(term).params)
            params[index] = float(value)
            if not self.editor.apply(SetParams(self.name, term, params)):
                self._refresh_params()  # back to the values in force

    def refresh(self, variable) -> None:
        unit = f" ({variable.unit})" if variable.unit else ""
        kind = "input" if self.editor.ruleset.is_input(variable.name) else "output"
        self.setTitle(f"{kind}: {variable.name}{unit}")
        current = self.term_combo.currentText()
        self.term_combo.clear()
        self.term_combo.addItems(variable.term_names())
        if current in variable.term_names():
            self.term_combo.setCurrentText(current)
        reach = max(1e6, 10 * max(abs(variable.range[0]), abs(variable.range[1])))
        for spin, value in ((self.lo_spin, variable.range[0]), (self.hi_spin, variable.range[1])):
            spin.blockSignals(True)
            if spin.maximum() < reach:
                spin.setRange(-reach, reach)
            spin.setValue(value)
            spin.blockSignals(False)
        shapes = self._shape_names()
        if [self.shape_combo.itemText(i) for i in range(self.shape_combo.count())] != shapes:
            self.shape_combo.clear()
            self.shape_combo.addItems(shapes)
        self.plot.setVisible(not self.functions)
        if not self.functions:
            self.plot.selected = self.term_combo.currentText() or None
            self.plot.set_variable(variable)
        self._sync_shape()

    def _sync_shape(self) -> None:
        name = self.term_combo.currentText()
        if name:
            self.shape_combo.setCurrentText(
                self.editor.ruleset.variable(self.name).term(name).shape
            )
        self._refresh_params()

    def _on_term_selected(self, term: str) -> None:
        self.term_combo.setCurrentText(term)
        self._sync_shape()

    def snapped(self, x: float) -> float:
        """``x`` on the snap step (unchanged when snapping is off)."""
        step = self.snap_spin.value()
        return round(x / step) * step if step > 0 else x

    def _on_vertex_moved(self, term: str, index: int, x: float) -> None:
        from stewart_gui.core.fuzzy.edits import MoveVertex

        if not self.editor.apply(MoveVertex(self.name, term, index, self.snapped(x))):
            self.plot.redraw()

    def _on_range_edited(self, end: str, value: float) -> None:
        """One end typed: only it changes (the other keeps its exact value)."""
        from stewart_gui.core.fuzzy.edits import SetRange

        lo, hi = self.editor.ruleset.variable(self.name).range
        lo, hi = (value, hi) if end == "lo" else (lo, value)
        if not self.editor.apply(SetRange(self.name, lo, hi)):
            self.refresh(self.editor.ruleset.variable(self.name))

    def _on_shape_chosen(self) -> None:
        term = self.term_combo.currentText()
        shape = self.shape_combo.currentText()
        if not term:
            return
        variable = self.editor.ruleset.variable(self.name)
        if variable.term(term).shape == shape:
            return
        from stewart_gui.core.fuzzy.edits import SetParams

        params = self._default_params(shape, *_term_span(variable, term, self.functions))
        edit = SetParams(self.name, term, params, shape)
        edit.description = f"shape of {self.name}.{term}"
        if not self.editor.apply(edit):
            self._sync_shape()

    def _on_add_clicked(self) -> None:
        name, ok = QInputDialog.getText(self, "Add term", f"New term of {self.name}:")
        if ok and name.strip():
            self.add_term(name.strip(), self.shape_combo.currentText())

    def add_term(self, name: str, shape: str = "triangle") -> bool:
        """Add a term of ``shape`` in the middle of the range."""
        from stewart_gui.core.fuzzy.edits import AddTerm
        from stewart_gui.core.fuzzy.model import Term

        if shape not in self._shape_names():
            shape = self._shape_names()[0]
        lo, hi = self.editor.ruleset.variable(self.name).range
        mid, half = (lo + hi) / 2, (hi - lo) / 8
        term = Term(name, shape, self._default_params(shape, mid - half, mid + half))
        return self.editor.apply(AddTerm(self.name, term))

    def _on_remove_clicked(self) -> None:
        from stewart_gui.core.fuzzy.edits import RemoveTerm

        term = self.term_combo.currentText()
        if term:
            self.editor.apply(RemoveTerm(self.name, term))

    def _on_rename_clicked(self) -> None:
        term = self.term_combo.currentText()
        if not term:
            return
        new, ok = QInputDialog.getText(self, "Rename term", f"New name for {term}:", text=term)
        if ok and new.strip() and new.strip() != term:
            self.rename_term(term, new.strip())

    def rename_term(self, term: str, new: str) -> bool:
        from stewart_gui.core.fuzzy.edits import RenameTerm

        return self.editor.apply(RenameTerm(self.name, term, new))


def _term_span(variable, term: str, functions: bool = False) -> tuple[float, float]:
    """Where a term lies (for the defaults of its new shape): its x parameters' span."""
    from stewart_gui.core.fuzzy.shapes import SHAPES

    t = variable.term(term)
    if functions or t.shape not in SHAPES:
        return variable.range
    xs = [t.params[i] for i in SHAPES[t.shape].position_params]
    lo, hi = min(xs), max(xs)
    if hi - lo < 1e-9:
        width = (variable.range[1] - variable.range[0]) / 8
        lo, hi = lo - width, hi + width
    return lo, hi


class RuleGrid(QTableWidget):
    """For two inputs: rows are the first input's terms, columns the second's; each cell holds
    the output term of the AND rule for that pair (or none)."""

    def __init__(self, parent: QWidget | None, *, editor: FuzzyEditor) -> None:
        super().__init__(parent)
        self.setObjectName("rule_grid")
        self.editor = editor
        self.output = ""
        self.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.verticalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)

    def refresh(self) -> None:
        rs = self.editor.ruleset
        a, b = rs.inputs[0], rs.inputs[1]
        out = rs.variable(self.output)
        self.clear()
        self.setRowCount(len(a.terms))
        self.setColumnCount(len(b.terms))
        self.setVerticalHeaderLabels([f"{a.name} {t}" for t in a.term_names()])
        self.setHorizontalHeaderLabels([f"{b.name} {t}" for t in b.term_names()])
        for r, ta in enumerate(a.term_names()):
            for c, tb in enumerate(b.term_names()):
                combo = QComboBox(self)
                combo.setObjectName(f"cell_{ta}_{tb}")
                combo.addItems([NO_TERM, *out.term_names()])
                _index, term = self.find(ta, tb)
                combo.setCurrentText(term or NO_TERM)
                _colour_cell(combo, out.term_names(), term)
                combo.activated.connect(
                    lambda _i, ta=ta, tb=tb, cb=combo: self.set_cell(ta, tb, cb.currentText())
                )
                self.setCellWidget(r, c, combo)
        self._fit_cells()

    def _fit_cells(self) -> None:
        """At least as wide as every cell's term and every header's title needs."""
        cells = [
            self.cellWidget(r, c) for r in range(self.rowCount()) for c in range(self.columnCount())
        ]
        if not cells:
            return
        header = self.horizontalHeader()
        fm = header.fontMetrics()
        titles = [self.horizontalHeaderItem(c).text() for c in range(self.columnCount())]
        column = max(
            max(cell.sizeHint().width() for cell in cells),
            max(fm.horizontalAdvance(t) for t in titles) + 12,
        )
        header.setMinimumSectionSize(column)
        self.verticalHeader().setMinimumSectionSize(max(c.sizeHint().height() for c in cells))
        width = self.verticalHeader().sizeHint().width() + column * self.columnCount()
        self.setMinimumWidth(width + 2 * self.frameWidth() + 2)

    def find(self, ta: str, tb: str) -> tuple[int | None, str | None]:
        """(index of the AND rule on exactly this pair, its term for the grid's output)."""
        rs = self.editor.ruleset
        a, b = rs.inputs[0].name, rs.inputs[1].name
        for i, rule in enumerate(rs.rules):
            pairs = {(cl.variable, cl.term) for cl in rule.antecedents if not cl.negated}
            if (
                len(rule.antecedents) == 2
                and rule.connective == "and"
                and pairs == {(a, ta), (b, tb)}
            ):
                for cons in rule.consequents:
                    if cons.variable == self.output:
                        return i, cons.term
                return i, None
        return None, None

    def set_cell(self, ta: str, tb: str, term: str) -> bool:
        """Make the rule for (ta, tb) conclude ``term`` (NO_TERM: no conclusion for this output)."""
        from stewart_gui.core.fuzzy.model import Clause, Consequent, Rule

        rs = self.editor.ruleset
        a, b = rs.inputs[0].name, rs.inputs[1].name
        index, current = self.find(ta, tb)
        if (current or NO_TERM) == term:
            return True
        from stewart_gui.core.fuzzy.edits import AddRule, RemoveRule, ReplaceRule

        label = f"rule {a} {ta}, {b} {tb} → {term}"
        edit: AddRule | RemoveRule | ReplaceRule
        if index is None:
            edit = AddRule(Rule([Clause(a, ta), Clause(b, tb)], [Consequent(self.output, term)]))
        else:
            old = rs.rules[index]
            cons = [c for c in old.consequents if c.variable != self.output]
            if term != NO_TERM:
                cons.append(Consequent(self.output, term))
            if not cons:
                edit = RemoveRule(index)
            else:
                rule = Rule(
                    [Clause(c.variable, c.term, c.negated) for c in old.antecedents],
                    cons,
                    old.connective,
                    old.weight,
                )
                edit = ReplaceRule(index, rule)
        edit.description = label
        return self.editor.apply(edit)


def _colour_cell(combo: QComboBox, terms: list[str], term: str | None) -> None:
    """Tint a grid cell with its output term's colour (the same as on the output's plot)."""
    from stewart_gui.widgets.style import TERM_COLOURS

    if term is None or term not in terms:
        combo.setStyleSheet("QComboBox { background: #f3f3f3; color: #999; }")
        return
    r, g, b = TERM_COLOURS[terms.index(term) % len(TERM_COLOURS)]
    combo.setStyleSheet(f"QComboBox {{ background: rgba({r},{g},{b},90); font-weight: bold; }}")


class RuleList(QTableWidget):
    """Every rule as text with its weight (editable), for any number of inputs."""

    def __init__(self, parent: QWidget | None, *, editor: FuzzyEditor) -> None:
        super().__init__(0, 3, parent)
        self.setObjectName("rule_list")
        self.editor = editor
        self.setHorizontalHeaderLabels(["Rule", "Weight", "Firing"])
        self.horizontalHeader().setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
        self.verticalHeader().setDefaultSectionSize(22)
        self.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        self.setSelectionBehavior(QTableWidget.SelectionBehavior.SelectRows)

    def refresh(self) -> None:
        rules = self.editor.ruleset.rules
        self.setRowCount(len(rules))
        for i, rule in enumerate(rules):
            item = QTableWidgetItem(rule.describe())
            item.setToolTip(rule.describe())
            self.setItem(i, 0, item)
            spin = QDoubleSpinBox(self)
            spin.setObjectName(f"spin_weight_{i}")
            spin.setRange(0.0, 1.0)
            spin.setDecimals(4)
            spin.setSingleStep(0.1)
            spin.setValue(rule.weight)
            spin.setKeyboardTracking(False)
            spin.valueChanged.connect(lambda w, i=i: self._on_weight_edited(i, w))
            self.setCellWidget(i, 1, spin)
            self.setItem(i, 2, QTableWidgetItem(""))

    def show_firing(
        self,
        strengths: np.ndarray | None,
        activations: np.ndarray | None = None,
        rule_outputs: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Each rule's firing strength (and, for a weighted rule, strength × weight; for a
        Sugeno system, the value of the rule's output function)."""
        for i in range(self.rowCount()):
            item = self.item(i, 2)
            if item is None:
                continue
            if strengths is None or i >= len(strengths):
                item.setText("")
                item.setBackground(QBrush())
                continue
            f = float(strengths[i])
            a = f if activations is None else float(activations[i])
            text = f"{f:.2f}" if abs(a - f) < 1e-12 else f"{f:.2f} → {a:.2f}"
            values = [
                f"{name} {z[i]:+.3g}"
                for name, z in (rule_outputs or {}).items()
                if i < len(z) and z[i] == z[i]  # NaN: the rule does not name it
            ]
            item.setText(text + (f" · {', '.join(values)}" if values else ""))
            item.setBackground(
                QBrush(QColor(46, 157, 87, int(30 + 200 * f)) if f > 0 else QColor(0, 0, 0, 0))
            )

    def _on_weight_edited(self, index: int, weight: float) -> None:
        from stewart_gui.core.fuzzy.edits import SetRuleWeight

        if not self.editor.apply(SetRuleWeight(index, float(weight))):
            self.refresh()


class RuleComposer(QWidget):
    """Build a rule for any number of inputs: a term (or "any") and NOT per input, AND or OR,
    a term per output, a weight; and remove the rule selected in the list."""

    ANY = "(any)"

    def __init__(self, parent: QWidget | None, *, editor: FuzzyEditor) -> None:
        super().__init__(parent)
        self.setObjectName("rule_composer")
        self.editor = editor
        self._layout = QHBoxLayout(self)
        self._layout.setContentsMargins(0, 0, 0, 0)
        self.inputs: dict[str, tuple[QComboBox, QCheckBox]] = {}
        self.outputs: dict[str, QComboBox] = {}

    def refresh(self) -> None:
        while self._layout.count():
            item = self._layout.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        rs = self.editor.ruleset
        self.inputs, self.outputs = {}, {}
        self._layout.addWidget(QLabel("IF"))
        for v in rs.inputs:
            neg = QCheckBox("not", self)
            neg.setObjectName(f"check_not_{v.name}")
            combo = QComboBox(self)
            combo.setObjectName(f"combo_if_{v.name}")
            combo.addItems([self.ANY, *v.term_names()])
            self._layout.addWidget(QLabel(v.name))
            self._layout.addWidget(neg)
            self._layout.addWidget(combo)
            self.inputs[v.name] = (combo, neg)
        self.connective = QComboBox(self)
        self.connective.setObjectName("combo_connective")
        self.connective.addItems(["and", "or"])
        self._layout.addWidget(self.connective)
        self._layout.addWidget(QLabel("THEN"))
        for v in rs.outputs:
            combo = QComboBox(self)
            combo.setObjectName(f"combo_then_{v.name}")
            combo.addItems([NO_TERM, *v.term_names()])
            self._layout.addWidget(QLabel(v.name))
            self._layout.addWidget(combo)
            self.outputs[v.name] = combo
        self.weight = QDoubleSpinBox(self)
        self.weight.setObjectName("spin_new_weight")
        self.weight.setRange(0.0, 1.0)
        self.weight.setSingleStep(0.1)
        self.weight.setValue(1.0)
        self._layout.addWidget(self.weight)
        add = QPushButton("Add rule", self)
        add.setObjectName("button_add_rule")
        add.clicked.connect(self.add_rule)
        remove = QPushButton("Remove selected", self)
        remove.setObjectName("button_remove_rule")
        remove.clicked.connect(self._on_remove_clicked)
        self._layout.addWidget(add)
        self._layout.addWidget(remove)
        self._layout.addStretch(1)

    def add_rule(self) -> bool:
        """Add the rule the combos describe (refused, with the reason, if it is incomplete)."""
        from stewart_gui.core.fuzzy import Clause, Consequent, Rule

        clauses = [
            Clause(name, combo.currentText(), neg.isChecked())
            for name, (combo, neg) in self.inputs.items()
            if combo.currentText() != self.ANY
        ]
        cons = [
            Consequent(name, combo.currentText())
            for name, combo in self.outputs.items()
            if combo.currentText() != NO_TERM
        ]
        if not clauses or not cons:
            self.editor.show_message(
                "A rule needs at least one input term and one output term", error=True
            )
            return False
        from stewart_gui.core.fuzzy.edits import AddRule

        rule = Rule(clauses, cons, self.connective.currentText(), float(self.weight.value()))
        return self.editor.apply(AddRule(rule))

    def _on_remove_clicked(self) -> None:
        from stewart_gui.core.fuzzy.edits import RemoveRule

        row = self.editor.rule_list.currentRow()
        if row >= 0:
            self.editor.apply(RemoveRule(row))


class SurfaceView(pg.GraphicsLayoutWidget):
    """The controller's output over the first two inputs, with the live point and the gaps."""

    point_clicked = Signal(float, float)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("surface_view")
        self.setBackground((250, 250, 252))
        self.plot = self.addPlot()
        self.plot.setMenuEnabled(False)
        self.plot.hideButtons()
        self.image = pg.ImageItem(axisOrder="row-major")
        self.plot.addItem(self.image)
        self.gaps = pg.ImageItem(axisOrder="row-major")
        self.gaps.setZValue(5)
        self.plot.addItem(self.gaps)
        self.bar = pg.ColorBarItem(colorMap=pg.colormap.get("CET-D1"), interactive=False, width=14)
        self.bar.setImageItem(self.image, insert_in=self.plot)
        self.marker = pg.ScatterPlotItem(
            size=14, symbol="o", pen=pg.mkPen("k", width=2), brush=pg.mkBrush(255, 255, 255, 200)
        )
        self.marker.setZValue(10)
        self.plot.addItem(self.marker)
        self.values: np.ndarray | None = None
        self.axes: tuple[np.ndarray, np.ndarray] | None = None
        self.scene().sigMouseClicked.connect(self._on_clicked)

    def set_surface(
        self,
        x: np.ndarray,
        y: np.ndarray,
        z: np.ndarray,
        gap_mask: np.ndarray,
        labels: tuple[str, str, str],
        z_range: tuple[float, float],
    ) -> None:
        """``z[j, i]`` is the output at (x[i], y[j]); ``gap_mask`` is True where no rule fires."""
        self.values, self.axes = z, (x, y)
        dx, dy = x[1] - x[0], y[1] - y[0]
        rect = (x[0] - dx / 2, y[0] - dy / 2, x[-1] - x[0] + dx, y[-1] - y[0] + dy)
        self.image.setImage(z, autoLevels=False)
        self.image.setRect(*rect)
        self.bar.setLevels(z_range)
        rgba = np.zeros(gap_mask.shape + (4,), np.uint8)
        rgba[gap_mask] = GAP_RGBA
        self.gaps.setImage(rgba, autoLevels=False)
        self.gaps.setRect(*rect)
        self.plot.setLabel("bottom", labels[0])
        self.plot.setLabel("left", labels[1])
        self.plot.setTitle(f"{labels[2]} (dark grey: no rule fires)")
        self.plot.setRange(xRange=(x[0], x[-1]), yRange=(y[0], y[-1]), padding=0)

    def set_point(self, x: float | None, y: float | None) -> None:
        if x is None or y is None:
            self.marker.setData([], [])
        else:
            self.marker.setData([x], [y])

    def _on_clicked(self, event) -> None:
        if event.button() != Qt.MouseButton.LeftButton or self.axes is None:
            return
        p = self.plot.vb.mapSceneToView(event.scenePos())
        x, y = self.axes
        if x[0] <= p.x() <= x[-1] and y[0] <= p.y() <= y[-1]:
            self.point_clicked.emit(float(p.x()), float(p.y()))


class FuzzyEditor(QWidget):
    """Edit a rule set with the mouse.

    Parameters
    ----------
    ruleset : RuleSet
        The rule set to edit (with ``apply_edit``: the station's own, which it edits).
    apply_edit : callable, optional
        Applies an edit command (``Station.apply_edit``: applies, compiles once, swaps the
        controller; raises ValueError/EditRefused when refused). Without it the editor
        applies edits to ``ruleset`` itself.
    current : callable, optional
        Returns the rule set in force after an edit (the station's ``ruleset``).
    on_change : callable, optional
        Called with the rule set after every accepted edit, undo and redo.
    """

    def __init__(
        self,
        parent: QWidget | None = None,
        *,
        ruleset,
        apply_edit: Callable | None = None,
        current: Callable | None = None,
        on_change: Callable | None = None,
    ) -> None:
        super().__init__(parent)
        self.setObjectName("fuzzy_editor")
        self.ruleset = ruleset
        self._apply_edit = apply_edit
        self._current = current
        self._on_change = on_change
        self.undo_stack = QUndoStack(self)
        self.undo_stack.setObjectName("undo_stack")
        self.operating_point: dict[str, float] = {}
        self.outputs: dict[str, float] = {}
        self.engine = None

        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        bar = QHBoxLayout()
        self.undo_button = QPushButton("Undo", self)
        self.undo_button.setObjectName("button_undo")
        self.undo_button.clicked.connect(self.undo_stack.undo)
        self.redo_button = QPushButton("Redo", self)
        self.redo_button.setObjectName("button_redo")
        self.redo_button.clicked.connect(self.undo_stack.redo)
        undo_action = self.undo_stack.createUndoAction(self)
        undo_action.setShortcuts(QKeySequence.keyBindings(QKeySequence.StandardKey.Undo))
        redo_action = self.undo_stack.createRedoAction(self)
        redo_keys = QKeySequence.keyBindings(QKeySequence.StandardKey.Redo)
        extra = [QKeySequence(k) for k in ("Ctrl+Shift+Z", "Ctrl+Y")]
        redo_action.setShortcuts(  # once each: a key bound twice is ambiguous and does nothing
            [*redo_keys, *(k for k in extra if k not in redo_keys)]
        )
        self._undo_redo_keys = [*undo_action.shortcuts(), *redo_action.shortcuts()]
        for action in (undo_action, redo_action):
            action.setShortcutContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            self.addAction(action)
        self._undo_keys = _UndoKeys(self)
        app = QApplication.instance()
        if app is not None:
            app.installEventFilter(self._undo_keys)
        self.undo_stack.canUndoChanged.connect(self.undo_button.setEnabled)
        self.undo_stack.canRedoChanged.connect(self.redo_button.setEnabled)
        self.undo_button.setEnabled(False)
        self.redo_button.setEnabled(False)
        bar.addWidget(self.undo_button)
        bar.addWidget(self.redo_button)
        self.modified_label = QLabel("", self)
        self.modified_label.setObjectName("label_modified")
        self.modified_label.setToolTip("The rule set differs from the one loaded or saved")
        self.undo_stack.cleanChanged.connect(self._on_clean_changed)
        bar.addWidget(self.modified_label)
        self.message = QLabel(self)
        self.message.setObjectName("label_fuzzy_message")
        self.message.setWordWrap(True)
        bar.addWidget(self.message, 1)
        layout.addLayout(bar)
        self.controller_row = FlowRow()
        layout.addLayout(self.controller_row)
        self.gain_spins: dict[str, QDoubleSpinBox] = {}

        splitter = QSplitter(Qt.Orientation.Horizontal, self)
        scroll = QScrollArea(splitter)
        scroll.setWidgetResizable(True)
        self._variables_box = QWidget(scroll)
        self._variables_layout = QVBoxLayout(self._variables_box)
        self._variables_layout.setContentsMargins(0, 0, 0, 0)
        scroll.setWidget(self._variables_box)
        splitter.addWidget(scroll)

        self.tabs = QTabWidget(splitter)
        self.tabs.setObjectName("tabs_rules")
        grid_page = QWidget(self.tabs)
        grid_layout = QVBoxLayout(grid_page)
        grid_layout.setContentsMargins(2, 2, 2, 2)
        row = QHBoxLayout()
        row.addWidget(QLabel("Output"))
        self.grid_output = QComboBox(grid_page)
        self.grid_output.setObjectName("combo_grid_output")
        self.grid_output.activated.connect(self._on_grid_output_chosen)
        row.addWidget(self.grid_output, 1)
        grid_layout.addLayout(row)
        self.grid = RuleGrid(grid_page, editor=self)
        grid_layout.addWidget(self.grid, 1)
        self.grid_note = QLabel("The grid needs exactly two inputs; see the rule list.", grid_page)
        grid_layout.addWidget(self.grid_note)
        self.tabs.addTab(grid_page, "Rule grid")
        rules_page = QWidget(self.tabs)
        rules_layout = QVBoxLayout(rules_page)
        rules_layout.setContentsMargins(2, 2, 2, 2)
        self.rule_list = RuleList(rules_page, editor=self)
        rules_layout.addWidget(self.rule_list, 1)
        composer_scroll = QScrollArea(rules_page)
        composer_scroll.setWidgetResizable(True)
        composer_scroll.setFixedHeight(48)
        self.composer = RuleComposer(composer_scroll, editor=self)
        composer_scroll.setWidget(self.composer)
        rules_layout.addWidget(composer_scroll)
        self.tabs.addTab(rules_page, "Rules && firing")
        surface_page = QWidget(self.tabs)
        surface_layout = QVBoxLayout(surface_page)
        surface_layout.setContentsMargins(2, 2, 2, 2)
        self.surface = SurfaceView(surface_page)
        self.surface.point_clicked.connect(self._on_surface_clicked)
        surface_layout.addWidget(self.surface, 1)
        self.gap_label = QLabel(surface_page)
        self.gap_label.setObjectName("label_coverage")
        self.gap_label.setWordWrap(True)
        surface_layout.addWidget(self.gap_label)
        self.tabs.addTab(surface_page, "Surface")
        self.surface_page = surface_page
        self._surface_dirty = True
        self.tabs.currentChanged.connect(self._on_tab_changed)
        splitter.addWidget(self.tabs)
        splitter.setSizes([520, 420])
        layout.addWidget(splitter, 1)
        self.splitter = splitter

        self.variable_editors: dict[str, VariableEditor] = {}
        self._install(ruleset.to_dict(), notify=False, keep_object=ruleset)

    def resizeEvent(self, event) -> None:
        """Variables beside the rules when there is room, above them when the pane is narrow."""
        super().resizeEvent(event)
        needed = (
            VARIABLES_MIN_PX + self.tabs.minimumSizeHint().width() + self.splitter.handleWidth()
        )
        side_by_side = event.size().width() >= needed
        orientation = Qt.Orientation.Horizontal if side_by_side else Qt.Orientation.Vertical
        if self.splitter.orientation() != orientation:
            self.splitter.setOrientation(orientation)
            # Above each other, the variables' plots get a little more than half the height.
            length = event.size().width() if side_by_side else event.size().height()
            self.splitter.setSizes([int(length * 0.55), int(length * 0.45)])

    # ------------------------------------------------------------------ edits
    def apply(self, edit) -> bool:
        """Apply an edit command as one undoable step; False (and the reason shown) if refused.

        A refused edit leaves the rule set exactly as it was.
        """
        if not self._run(edit, edit.description):
            return False
        self.undo_stack.push(_EditStep(self, edit))
        return True

    def _run(self, edit, message: str) -> bool:
        """Apply ``edit`` once (through the station when there is one), then show it."""
        before = self.ruleset.to_dict()
        try:
            if self._apply_edit is not None:
                self._apply_edit(edit)
            else:
                edit.apply(self.ruleset)
        except ValueError as exc:  # EditRefused, or a result that does not compile
            self.show_message(str(exc), error=True)
            return False
        current = self._current() if self._current is not None else None
        if current is not None:
            self.ruleset = current
        self.show_message(message)
        if self.ruleset.to_dict() != before:
            self._refresh_all()
            self._notify()
        return True

    def mark_clean(self) -> None:
        """The rule set as it is now counts as saved (no "modified" mark)."""
        self.undo_stack.setClean()

    def _on_clean_changed(self, clean: bool) -> None:
        self.modified_label.setText("" if clean else "● modified")

    def set_ruleset(self, ruleset, *, keep_history: bool = False) -> None:
        """Edit another rule set (a new controller): the undo history starts again, unless
        ``keep_history`` (the switch is itself a step on the stack)."""
        if not keep_history:
            self.undo_stack.clear()
        self._install(ruleset.to_dict(), notify=False, keep_object=ruleset)

    def undo(self) -> None:
        self.undo_stack.undo()

    def redo(self) -> None:
        self.undo_stack.redo()

    def _install(self, data: dict, *, notify: bool = True, keep_object=None) -> None:
        from stewart_gui.core.fuzzy.model import RuleSet

        self.ruleset = keep_object if keep_object is not None else RuleSet.from_dict(data)
        names = [v.name for v in [*self.ruleset.inputs, *self.ruleset.outputs]]
        if list(self.variable_editors) != names:
            for ed in self.variable_editors.values():
                ed.setParent(None)
                ed.deleteLater()
            self.variable_editors = {}
            for name in names:
                ed = VariableEditor(self._variables_box, editor=self, name=name)
                self._variables_layout.addWidget(ed)
                self.variable_editors[name] = ed
            self.grid_output.clear()
            self.grid_output.addItems([v.name for v in self.ruleset.outputs])
            self.grid.output = self.ruleset.outputs[0].name if self.ruleset.outputs else ""
            self.operating_point = {
                v.name: (v.range[0] + v.range[1]) / 2 for v in self.ruleset.inputs
            }
        self._refresh_all()
        if notify:
            self._notify()

    def _notify(self) -> None:
        if self._on_change is not None:
            self._on_change(self.ruleset)

    def show_message(self, text: str, *, error: bool = False) -> None:
        self.message.setStyleSheet("color: #c62828;" if error else "color: #2e7d32;")
        self.message.setText(text)

    # ---------------------------------------------------------------- display
    def _refresh_all(self) -> None:
        from stewart_gui.core.fuzzy.engine import compile_ruleset

        rs = self.ruleset
        for v in [*rs.inputs, *rs.outputs]:
            self.variable_editors[v.name].refresh(v)
        self._refresh_controller_row()
        two = len(rs.inputs) == 2 and bool(rs.outputs)
        self.grid.setVisible(two)
        self.grid_note.setVisible(not two)
        if two:
            self.grid.refresh()
        self.rule_list.refresh()
        if list(self.composer.inputs) != [v.name for v in rs.inputs] or list(
            self.composer.outputs
        ) != [v.name for v in rs.outputs]:
            self.composer.refresh()
        self.engine = compile_ruleset(rs)
        self._surface_dirty = True
        if self.tabs.currentWidget() is self.surface_page:
            self.ensure_surface()
        self.set_operating_point(self.operating_point)

    def _refresh_controller_row(self) -> None:
        """The controller's gains (one per bound input) and output limit, and Bind…."""
        rs = self.ruleset
        while self.controller_row.count():
            item = self.controller_row.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self.gain_spins = {}
        b = rs.binding
        self.controller_row.addWidget(
            QLabel("Controller:" if b is not None else "Controller (binding guessed):")
        )
        if b is not None:
            for name, ib in b.inputs.items():
                self.controller_row.addWidget(QLabel(f"gain {name}"))
                spin = _number_spin(self, f"spin_gain_{name}", ib.gain, 4)
                spin.setRange(1e-6, 1e6)
                spin.valueChanged.connect(lambda g, n=name: self.set_gain(n, g))
                self.controller_row.addWidget(spin)
                self.gain_spins[name] = spin
            self.controller_row.addWidget(QLabel("output limit °"))
            self.limit_spin = _number_spin(self, "spin_output_limit", b.output_limit_deg or 0.0, 2)
            self.limit_spin.setRange(0.0, 90.0)
            self.limit_spin.setSpecialValueText("none")
            self.limit_spin.valueChanged.connect(self.set_output_limit)
            self.controller_row.addWidget(self.limit_spin)
        bind = QPushButton("Bind…", self)
        bind.setObjectName("button_bind")
        bind.setToolTip("Map this rule set's inputs and outputs to the ball and the plate")
        bind.clicked.connect(self.open_binding_dialog)
        self.controller_row.addWidget(bind)
        self.controller_row.addStretch(1)

    def set_gain(self, name: str, gain: float) -> bool:
        from stewart_gui.core.fuzzy.edits import SetGain

        return self.apply(SetGain(name, gain))

    def set_output_limit(self, limit_deg: float) -> bool:
        """Bound the controller's tilt commands (0: no limit of its own)."""
        import dataclasses

        from stewart_gui.core.fuzzy.edits import SetBinding

        b = self.ruleset.binding
        if b is None:
            return False
        edit = SetBinding(dataclasses.replace(b, output_limit_deg=limit_deg or None))
        edit.description = "output limit"
        return self.apply(edit)

    def open_binding_dialog(self):
        """The binding dialog for this rule set; accepting it applies the binding (one edit)."""
        from stewart_gui.widgets.binding_dialog import BindingDialog

        dialog = BindingDialog(self, ruleset=self.ruleset)
        dialog.bound.connect(self.apply_binding)
        dialog.show()  # not modal: nothing stands between the user and the E-STOP
        return dialog

    def apply_binding(self, binding) -> bool:
        from stewart_gui.core.fuzzy.edits import SetBinding

        return self.apply(SetBinding(binding))

    def _on_tab_changed(self) -> None:
        if self.tabs.currentWidget() is self.surface_page:
            self.ensure_surface()
        self.set_operating_point(self.operating_point)

    def ensure_surface(self) -> None:
        """Compute the control surface if an edit changed it (it is drawn only when shown)."""
        if self._surface_dirty:
            self._surface_dirty = False
            self._refresh_surface()

    def _refresh_surface(self) -> None:
        rs = self.ruleset
        if len(rs.inputs) < 2 or not rs.outputs:
            return
        a, b = rs.inputs[0], rs.inputs[1]
        out = rs.variable(self.grid.output or rs.outputs[0].name)
        x = np.linspace(*a.range, SURFACE_POINTS)
        y = np.linspace(*b.range, SURFACE_POINTS)
        gx, gy = np.meshgrid(x, y)
        values = {a.name: gx.ravel(), b.name: gy.ravel()}
        for other in rs.inputs[2:]:
            values[other.name] = np.full(
                gx.size, self.operating_point.get(other.name, sum(other.range) / 2)
            )
        z = np.asarray(self.engine.evaluate_many(values)[out.name]).reshape(gx.shape)
        if len(rs.inputs) == 2:
            # Same grid as ours, indexed [x, y]: transpose to our [y, x] image rows.
            _axes, best = rs.firing_on_grid(SURFACE_POINTS)
            gaps = best.T <= 1e-9
        else:
            gaps = np.zeros(gx.shape, bool)
        self.surface.set_surface(x, y, z, gaps, (a.name, b.name, out.name), tuple(out.range))
        found = rs.coverage_gaps()
        self.gap_label.setText(
            "Coverage: every input combination fires a rule."
            if not found
            else "Coverage gaps: " + "; ".join(g.describe() for g in found[:3])
        )

    def set_operating_point(self, values: dict[str, float]) -> None:
        """Show the controller at these inputs: live marks, rule firing, output sets."""
        rs = self.ruleset
        point = {}
        for v in rs.inputs:
            lo, hi = v.range
            point[v.name] = float(np.clip(values.get(v.name, (lo + hi) / 2), lo, hi))
        self.operating_point = point
        result = self.engine.infer(point)
        self.outputs = dict(result.outputs)
        for v in rs.inputs:
            self.variable_editors[v.name].plot.set_live_value(point[v.name])
            self.variable_editors[v.name].value_label.setText(f"now {point[v.name]:+.1f} {v.unit}")
        for v in rs.outputs:
            ed = self.variable_editors[v.name]
            default = " (no rule fires: default)" if v.name in result.defaulted else ""
            ed.value_label.setText(
                f"<b>output {self.outputs.get(v.name, 0):+.2f} {v.unit}</b>" + default
            )
            if ed.functions:  # a Sugeno output has no sets to draw
                continue
            ed.plot.set_live_value(self.outputs.get(v.name))
            x, mu = result.aggregated.get(v.name, (None, None))
            ed.plot.set_aggregate(x, mu)
        if on_screen(self.rule_list):  # 25 table cells: only when someone can see them
            self.rule_list.show_firing(result.firing, result.activation, result.rule_outputs)
        if len(rs.inputs) >= 2:
            self.surface.set_point(point[rs.inputs[0].name], point[rs.inputs[1].name])

    def _on_surface_clicked(self, x: float, y: float) -> None:
        rs = self.ruleset
        self.set_operating_point(
            {**self.operating_point, rs.inputs[0].name: x, rs.inputs[1].name: y}
        )

    def _on_grid_output_chosen(self) -> None:
        self.grid.output = self.grid_output.currentText()
        self.grid.refresh()
        self._surface_dirty = True
        if self.tabs.currentWidget() is self.surface_page:
            self.ensure_surface()
