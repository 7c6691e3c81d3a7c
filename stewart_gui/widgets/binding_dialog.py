"""The binding dialog: how a rule set from elsewhere (a .fis file) connects to the platform.

For each of the rule set's inputs the user picks what feeds it (x, y, dx, dy, the error of an
axis…) and a scale factor; for each output, roll or pitch (or nothing) and a scale factor; and
the controller's output limit. Accepting emits ``bound(binding)`` when the binding is valid for
the rule set (else the dialog says why and stays open); the editor applies it as one edit, and
.fis export keeps it in the file's ``% stewart-gui binding`` line.

Not modal: the E-STOP stays reachable while it is open.
"""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QVBoxLayout,
    QWidget,
)

#: what can feed an input: (label, signal, axis); per-axis rule sets run once per axis
PER_AXIS_SOURCES = (
    ("error (position − set point)", "error", None),
    ("rate (ball velocity)", "rate", None),
    ("position", "position", None),
)
TWO_AXIS_SOURCES = (
    ("x error", "error", "x"),
    ("y error", "error", "y"),
    ("dx (x velocity)", "rate", "x"),
    ("dy (y velocity)", "rate", "y"),
    ("x position", "position", "x"),
    ("y position", "position", "y"),
)
UNUSED = "(not used)"
MODES = (("per-axis: one output, run for x and for y", "per-axis"), ("two-axis", "two-axis"))


def _scale(parent: QWidget, name: str, value: float) -> QDoubleSpinBox:
    spin = QDoubleSpinBox(parent)
    spin.setObjectName(name)
    spin.setDecimals(6)
    spin.setRange(-1e6, 1e6)
    spin.setValue(value)
    spin.setToolTip("Scale factor (the value is multiplied by it)")
    return spin


class BindingDialog(QDialog):
    """Map a rule set's inputs and outputs to the ball and the plate."""

    bound = Signal(object)  # the Binding, once accepted and valid

    def __init__(self, parent: QWidget | None = None, *, ruleset) -> None:
        super().__init__(parent)
        self.setObjectName("binding_dialog")
        self.setWindowTitle(f"Bind {ruleset.name}")
        self.setModal(False)
        self.ruleset = ruleset
        current = ruleset.binding or self._guess(ruleset)
        layout = QVBoxLayout(self)
        form = QFormLayout()
        self.mode = QComboBox(self)
        self.mode.setObjectName("combo_binding_mode")
        for label, mode in MODES:
            self.mode.addItem(label, mode)
        if current is not None:
            self.mode.setCurrentIndex(self.mode.findData(current.mode))
        self.mode.currentIndexChanged.connect(self._fill_sources)
        form.addRow("Mode", self.mode)
        self.input_combos: dict[str, QComboBox] = {}
        self.input_gains: dict[str, QDoubleSpinBox] = {}
        for v in ruleset.inputs:
            combo = QComboBox(self)
            combo.setObjectName(f"combo_bind_in_{v.name}")
            ib = current.inputs.get(v.name) if current is not None else None
            gain = _scale(self, f"spin_bind_gain_{v.name}", ib.gain if ib else 1.0)
            self.input_combos[v.name], self.input_gains[v.name] = combo, gain
            form.addRow(f"input {v.name} ← ", self._pair(combo, gain))
        self.output_combos: dict[str, QComboBox] = {}
        self.output_gains: dict[str, QDoubleSpinBox] = {}
        for v in ruleset.outputs:
            combo = QComboBox(self)
            combo.setObjectName(f"combo_bind_out_{v.name}")
            combo.addItems(["roll", "pitch", UNUSED])
            if current is not None and v.name in current.outputs:
                combo.setCurrentText(current.outputs[v.name])
            g = current.output_gains.get(v.name, 1.0) if current is not None else 1.0
            gain = _scale(self, f"spin_bind_out_gain_{v.name}", g)
            self.output_combos[v.name], self.output_gains[v.name] = combo, gain
            form.addRow(f"output {v.name} → ", self._pair(combo, gain))
        self.limit = QDoubleSpinBox(self)
        self.limit.setObjectName("spin_bind_limit")
        self.limit.setRange(0.0, 90.0)
        self.limit.setDecimals(2)
        self.limit.setSpecialValueText("none")
        if current is not None and current.output_limit_deg:
            self.limit.setValue(current.output_limit_deg)
        form.addRow("output limit (°)", self.limit)
        layout.addLayout(form)
        self.note = QLabel(self)
        self.note.setObjectName("label_binding_note")
        self.note.setWordWrap(True)
        layout.addWidget(self.note)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel, self
        )
        buttons.setObjectName("binding_buttons")
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout.addWidget(buttons)
        self._fill_sources()
        if current is not None:
            for name, ib in current.inputs.items():
                if name in self.input_combos:
                    self.choose_source(name, ib.signal, ib.axis)

    @staticmethod
    def _guess(ruleset):
        from stewart_gui.core.control import default_binding

        try:
            return default_binding(ruleset)
        except ValueError:
            return None

    def _pair(self, a: QWidget, b: QWidget) -> QWidget:
        box = QWidget(self)
        row = QHBoxLayout(box)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(a, 1)
        row.addWidget(QLabel("×"))
        row.addWidget(b)
        return box

    def sources(self) -> tuple:
        return PER_AXIS_SOURCES if self.mode.currentData() == "per-axis" else TWO_AXIS_SOURCES

    def _fill_sources(self) -> None:
        per_axis = self.mode.currentData() == "per-axis"
        for i, combo in enumerate(self.input_combos.values()):
            combo.clear()
            for label, signal, axis in self.sources():
                combo.addItem(label, f"{signal}:{axis or ''}")
            combo.setCurrentIndex(min(i, combo.count() - 1))
        for combo in self.output_combos.values():
            combo.setEnabled(not per_axis)

    def choose_source(self, name: str, signal: str, axis: str | None) -> None:
        """Pick what feeds input ``name`` (the per-axis lists have no axis)."""
        combo = self.input_combos[name]
        if self.mode.currentData() == "per-axis":
            axis = None
        index = combo.findData(f"{signal}:{axis or ''}")
        if index >= 0:
            combo.setCurrentIndex(index)

    def binding(self):
        """The binding the dialog shows now."""
        from stewart_gui.core.fuzzy import Binding, InputBinding

        mode = self.mode.currentData()
        inputs = {}
        for name, combo in self.input_combos.items():
            signal, _, axis = combo.currentData().partition(":")
            inputs[name] = InputBinding(signal, axis or None, self.input_gains[name].value())
        outputs, gains = {}, {}
        for name, combo in self.output_combos.items():
            if mode == "two-axis" and combo.currentText() != UNUSED:
                outputs[name] = combo.currentText()
            if self.output_gains[name].value() != 1.0:
                gains[name] = self.output_gains[name].value()
        return Binding(mode, inputs, outputs, gains, self.limit.value() or None)

    def problem(self) -> str | None:
        """Why the binding does not fit the rule set, or None."""
        candidate = self.ruleset.copy()
        candidate.binding = self.binding()
        errors = [i.message for i in candidate.errors() if i.code == "binding"]
        return errors[0] if errors else None

    def accept(self) -> None:
        why = self.problem()
        if why:
            self.note.setText(f"Not bound: {why}")
            self.note.setStyleSheet("color: #c62828;")
            return
        self.bound.emit(self.binding())
        super().accept()
