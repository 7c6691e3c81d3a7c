"""The file and text dialogs of the application, made so they never block the E-STOP.

Every pane asks for a file or a name through these functions (same arguments and results as
``QFileDialog.getOpenFileName`` / ``getSaveFileName`` and ``QInputDialog.getText``). Unlike
those, the dialog is **not modal**: the main window, and its E-STOP button, keep working while
it is open, and the loop keeps running (a run can be exported while it goes on). The dialog is
Qt's own widget dialog (never the platform's native one, whose event loop Qt cannot see), so Esc
inside it reaches the E-STOP guard, and it carries an E-STOP button of its own in case it covers
the main window's. One dialog at a time: asking for a second while one is open brings the first
to the front and returns "cancelled".
"""

from __future__ import annotations

from PySide6.QtCore import QEventLoop, Qt
from PySide6.QtWidgets import QDialog, QFileDialog, QInputDialog, QLineEdit, QWidget
from shiboken6 import isValid

from stewart_gui.widgets.estop import current_guard, estop_button

_open: QDialog | None = None


def current_dialog() -> QDialog | None:
    """The dialog open now (for tests and the E-STOP guard), or None."""
    return _open


def get_open_file_name(
    parent: QWidget | None = None,
    caption: str = "",
    directory: str = "",
    filter: str = "",  # noqa: A002 (Qt's name)
) -> tuple[str, str]:
    """(path, chosen filter), ``("", "")`` when cancelled; see the module's text."""
    return _file_dialog(parent, caption, directory, filter, QFileDialog.AcceptMode.AcceptOpen)


def get_save_file_name(
    parent: QWidget | None = None,
    caption: str = "",
    directory: str = "",
    filter: str = "",  # noqa: A002 (Qt's name)
) -> tuple[str, str]:
    """(path, chosen filter), ``("", "")`` when cancelled; asks before overwriting."""
    return _file_dialog(parent, caption, directory, filter, QFileDialog.AcceptMode.AcceptSave)


def get_text(
    parent: QWidget | None,
    title: str,
    label: str,
    echo: QLineEdit.EchoMode = QLineEdit.EchoMode.Normal,
    text: str = "",
) -> tuple[str, bool]:
    """(text, ok) as ``QInputDialog.getText``; see the module's text."""
    dialog = QInputDialog(parent)
    dialog.setObjectName("text_dialog")
    dialog.setWindowTitle(title)
    dialog.setLabelText(label)
    dialog.setTextEchoMode(echo)
    dialog.setTextValue(text)
    dialog.setInputMode(QInputDialog.InputMode.TextInput)
    accepted = _run(dialog)
    if not isValid(dialog):
        return "", False
    value = dialog.textValue() if accepted else ""
    dialog.deleteLater()
    return value, accepted


def _file_dialog(parent, caption, directory, filter_text, mode) -> tuple[str, str]:
    dialog = QFileDialog(parent, caption, directory, filter_text)
    dialog.setObjectName("file_dialog")
    dialog.setOption(QFileDialog.Option.DontUseNativeDialog, True)
    dialog.setAcceptMode(mode)
    dialog.setFileMode(
        QFileDialog.FileMode.ExistingFile
        if mode == QFileDialog.AcceptMode.AcceptOpen
        else QFileDialog.FileMode.AnyFile
    )
    if mode == QFileDialog.AcceptMode.AcceptSave and directory and "." in directory:
        dialog.selectFile(directory)
    accepted = _run(dialog)
    if not isValid(dialog):
        return "", ""
    files = dialog.selectedFiles() if accepted else []
    chosen = (files[0], dialog.selectedNameFilter()) if files else ("", "")
    dialog.deleteLater()
    return chosen


def _run(dialog: QDialog) -> bool:
    """Show ``dialog`` without modality and wait for it in a local event loop; True if it was
    accepted. Returns False at once if another dialog of ours is open (that one is raised)."""
    global _open
    if _open is not None:
        _open.raise_()
        _open.activateWindow()
        return False
    dialog.setWindowModality(Qt.WindowModality.NonModal)
    dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose, False)
    layout = dialog.layout()
    if layout is not None:  # an E-STOP of its own, in case the dialog covers the main one
        layout.addWidget(estop_button(dialog, current_guard()))
    result: list[int] = []
    loop = QEventLoop()
    dialog.finished.connect(lambda code: (result.append(code), loop.quit()))
    dialog.destroyed.connect(loop.quit)  # the window closed under it
    _open = dialog
    try:
        dialog.show()
        dialog.raise_()
        dialog.activateWindow()
        loop.exec()
    finally:
        _open = None
    return bool(result) and result[0] == QDialog.DialogCode.Accepted.value
