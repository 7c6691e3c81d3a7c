"""The Controller pane: choose the controller (presets, files, .fis, PID) and edit it.

Opening a file that cannot be read leaves the current controller untouched and says why.
Re-picking the controller in use does nothing; switching away from an edited rule set is a step
on the editor's undo stack (Undo brings the edits back), so no edit is lost silently.
Edits go to the session at once (the running loop uses them); "Save as…" writes the rule set.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from PySide6.QtCore import QTimer
from PySide6.QtGui import QUndoCommand
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QPushButton,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.core.station import controller_choices
from stewart_gui.widgets import dialogs
from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen


class _Switch(QUndoCommand):
    """A controller switch: (name, edited rule set JSON) before and after."""

    def __init__(self, pane: ControllerPane, before: tuple[str, str], after: tuple[str, str]):
        super().__init__(f"Controller: {after[0]}")
        self._pane, self._before, self._after = pane, before, after
        self._done = True  # pushed after the switch: the first redo() has nothing to do

    def redo(self) -> None:
        if self._done:
            self._done = False
            return
        self._pane._restore(*self._after)

    def undo(self) -> None:
        self._pane._restore(*self._before)


class ControllerPane(QWidget):
    """Controller choice above the fuzzy editor."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("controller_pane")
        self.session = session
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        row = FlowRow()
        row.addWidget(QLabel("Controller"))
        self.combo = QComboBox(self)
        self.combo.setObjectName("combo_controller")
        for name, label in controller_choices():  # the shipped presets, then PID
            self.combo.addItem(label, name)
        self.combo.setMinimumWidth(140)
        self.combo.activated.connect(self._on_controller_chosen)
        row.addWidget(self.combo)
        for text, name, slot in (
            ("Open…", "button_controller_open", self._on_open_clicked),
            ("Save as…", "button_controller_save", self._on_save_clicked),
            ("Export .fis…", "button_controller_export", self._on_export_clicked),
        ):
            button = QPushButton(text, self)
            button.setObjectName(name)
            button.clicked.connect(slot)
            row.addWidget(button)
        row.addStretch(1)
        layout.addLayout(row)

        from stewart_gui.widgets.fuzzy_editor import FuzzyEditor

        self.stack = QStackedWidget(self)
        rs = session.ruleset
        self.editor = FuzzyEditor(
            self.stack,
            ruleset=rs if rs is not None else _preset("fuzzy-pd"),
            apply_edit=session.apply_edit,
            current=lambda: session.ruleset,
        )
        self.stack.addWidget(self.editor)
        self._keep_history = False  # True while a switch that is itself undoable is made
        self.pid_note = self._pid_page()
        self.stack.addWidget(self.pid_note)
        layout.addWidget(self.stack, 1)
        self._sync()
        session.controller_changed.connect(self._on_controller_changed)
        self._last_point: dict = {}
        self._timer = QTimer(self)
        self._timer.setObjectName("controller_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._timer.start(100)

    def _pid_page(self) -> QWidget:
        """The PID baseline's three gains (it has no rule set to edit)."""
        from stewart_gui.core.control import PIDController

        page = QWidget(self.stack)
        form = QFormLayout(page)
        note = QLabel(
            "PID on the position error, per axis (the baseline the paper's "
            "fuzzy controllers are compared with).",
            page,
        )
        note.setWordWrap(True)
        form.addRow(note)
        defaults = PIDController()
        self.pid_spins: dict[str, QDoubleSpinBox] = {}
        for key, label in (("kp", "kp (°/mm)"), ("ki", "ki (°/(mm·s))"), ("kd", "kd (°/(mm/s))")):
            spin = QDoubleSpinBox(page)
            spin.setObjectName(f"spin_pid_{key}")
            spin.setDecimals(4)
            spin.setRange(0.0, 1.0)
            spin.setSingleStep(0.001)
            spin.setValue(float(self.session.settings.pid_gains.get(key, getattr(defaults, key))))
            spin.setKeyboardTracking(False)
            spin.valueChanged.connect(lambda v, k=key: self.session.set_pid_gains(**{k: v}))
            self.pid_spins[key] = spin
            form.addRow(label, spin)
        # The editor (and its Undo button) is hidden on this page: undoing the switch is here.
        undo = QPushButton("Undo switch", page)
        undo.setObjectName("button_pid_undo")
        undo.clicked.connect(self.editor.undo_stack.undo)
        undo.setEnabled(self.editor.undo_stack.canUndo())
        self.editor.undo_stack.canUndoChanged.connect(undo.setEnabled)
        form.addRow(undo)
        return page

    # ------------------------------------------------------------------ slots
    def _sync(self) -> None:
        name = self.session.settings.controller
        index = self.combo.findData(name)
        if index < 0:  # a file: show it as its own entry
            self.combo.addItem(Path(name).name, name)
            index = self.combo.count() - 1
        self.combo.setCurrentIndex(index)
        self.stack.setCurrentWidget(self.pid_note if name == "pid" else self.editor)

    def _on_controller_chosen(self, index: int) -> None:
        self.choose(self.combo.itemData(index))

    def choose(self, name_or_path: str) -> bool:
        """Switch to a preset, "pid" or a rule-set / .fis file; False (and a message) if refused."""
        settings = self.session.settings
        if name_or_path == settings.controller:  # already in use: keep its edits and history
            self._sync()
            self.show_message(f"Controller: {self.combo.currentText()} (already in use)")
            return True
        before = (settings.controller, settings.ruleset_json)
        edited = bool(before[1])
        self._keep_history = edited
        from stewart_gui.core.fuzzy import FisWarning

        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", FisWarning)
                self.session.set_controller(name_or_path)
        except (OSError, ValueError) as exc:
            self.show_message(f"Not loaded: {exc}", error=True)
            self._sync()
            return False
        finally:
            self._keep_history = False
        label = self.combo.currentText() or name_or_path
        notes = [str(w.message) for w in caught if issubclass(w.category, FisWarning)]
        note = f" — note: {'; '.join(notes)}" if notes else ""
        if edited:
            self.editor.undo_stack.push(_Switch(self, before, (name_or_path, "")))
            self.show_message(f"Controller: {label} (Undo brings your edited rule set back){note}")
        else:
            self.show_message(f"Controller: {label}{note}")
        return True

    def _restore(self, name: str, ruleset_json: str) -> None:
        """Undo/redo of a switch: that controller with that edit, the undo history kept."""
        self._keep_history = True
        try:
            self.session.set_controller(name, ruleset_json)
        except (OSError, ValueError) as exc:  # e.g. the file was deleted since
            self.show_message(f"Not restored: {exc}", error=True)
        finally:
            self._keep_history = False

    def _on_controller_changed(self) -> None:
        rs = self.session.ruleset
        if rs is not None:
            self.editor.set_ruleset(rs, keep_history=self._keep_history)
        self._sync()

    def _on_open_clicked(self) -> None:
        path, _ = dialogs.get_open_file_name(
            self, "Open controller", "", "Rule sets (*.json *.fis);;All files (*)"
        )
        if path:
            self.choose(path)

    def _on_save_clicked(self) -> None:
        if self.session.ruleset is None:
            return
        path, _ = dialogs.get_save_file_name(
            self, "Save rule set", "controller.json", "Rule sets (*.json)"
        )
        if path:
            self.save(Path(path))

    def save(self, path: Path) -> bool:
        try:
            self.editor.ruleset.save(path)
        except OSError as exc:
            self.show_message(f"Not saved: {exc}", error=True)
            return False
        self.editor.mark_clean()  # no longer "modified": this is what the file holds
        self.show_message(f"Saved {path.name}")
        return True

    def _on_export_clicked(self) -> None:
        path, _ = dialogs.get_save_file_name(
            self, "Export MATLAB .fis", "controller.fis", "FIS (*.fis)"
        )
        if path:
            self.export_fis(Path(path))

    def export_fis(self, path: Path) -> bool:
        from stewart_gui.core.control import copy_compensation
        from stewart_gui.core.fuzzy import write_fis

        try:
            write_fis(self.editor.ruleset, path)
            # a .fis holds the rules only: the compensation goes beside it (NAME.control.toml)
            extra = copy_compensation(self.session.settings.controller, path)
        except (OSError, ValueError) as exc:
            self.show_message(f"Not exported: {exc}", error=True)
            return False
        if extra is None:
            self.show_message(f"Exported {path.name}")
        else:
            self.show_message(
                f"Exported {path.name}: the .fis holds the rules only; the compensation "
                f"(latency prediction, feedforward, integral) is in {extra.name} beside it"
            )
        return True

    def show_message(self, text: str, *, error: bool = False) -> None:
        self.editor.show_message(text, error=error)

    @property
    def message(self) -> QLabel:
        return self.editor.message

    def _on_refresh(self) -> None:
        if not on_screen(self) or not self.session.running:
            return
        point = self.session.controller_inputs()
        if point and point != self._last_point:
            self._last_point = point
            self.editor.set_operating_point(point)

    def shutdown(self) -> None:
        self._timer.stop()


def _preset(name: str):
    from stewart_gui.core.fuzzy.presets import load_preset

    return load_preset(name)
