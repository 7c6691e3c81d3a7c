"""Does the window fit its screen? Widgets whose text is cut, found by measuring them.

:func:`clipped_widgets` walks every visible button, label, combo box and table header of a window
and compares what each is given with what its text needs: a widget narrower than its size hint
(or, for a word-wrapped label, shorter than the height its text wraps to), a header section
narrower than its title, a widget cut by the edge of the pane it sits in. A label that elides
its text on purpose (:class:`~stewart_gui.widgets.reflow.ElidedLabel`) passes when its tooltip
holds the whole text.

The layout tests run it at laptop sizes; ``python -m stewart_gui.widgets.fit WIDTHxHEIGHT``
prints what it finds for the real window.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractButton,
    QAbstractScrollArea,
    QComboBox,
    QHeaderView,
    QLabel,
    QStyle,
    QStyleOptionComboBox,
    QTableWidget,
    QWidget,
)

from stewart_gui.widgets.reflow import ElidedLabel


def _name(widget: QWidget) -> str:
    text = ""
    if isinstance(widget, (QAbstractButton, QLabel)):
        text = widget.text()
    elif isinstance(widget, QComboBox):
        text = widget.currentText()
    label = widget.objectName() or type(widget).__name__
    return f"{label} {text!r}" if text else label


def _scrolls_vertically(widget: QWidget) -> bool:
    """Inside a scroll area that shows its vertical scroll bar (being cut at the bottom or the
    top is then scrolling, not clipping)."""
    parent = widget.parentWidget()
    while parent is not None:
        if isinstance(parent, QAbstractScrollArea) and parent.verticalScrollBar().isVisible():
            return True
        parent = parent.parentWidget()
    return False


def _cut_by_parent(widget: QWidget) -> str:
    seen = widget.visibleRegion().boundingRect()
    if seen.width() < widget.width():
        return f"cut by its pane's edge: {seen.width()} of {widget.width()} px wide shown"
    if seen.height() < widget.height() and not _scrolls_vertically(widget):
        return f"cut by its pane's edge: {seen.height()} of {widget.height()} px high shown"
    return ""


def _text_problem(widget: QWidget) -> str:
    if isinstance(widget, ElidedLabel):
        if widget.is_elided() and widget.full_text() not in widget.toolTip():
            return "elided without a tooltip"
        return ""
    if isinstance(widget, QLabel):
        if not widget.text() or widget.pixmap() is not None and not widget.pixmap().isNull():
            return ""
        if widget.wordWrap():
            needed = widget.heightForWidth(widget.width())
            if needed > widget.height():
                return f"wrapped text needs {needed} px high, has {widget.height()}"
            return ""
    elif isinstance(widget, QComboBox):
        option = QStyleOptionComboBox()
        widget.initStyleOption(option)
        field = widget.style().subControlRect(
            QStyle.ComplexControl.CC_ComboBox,
            option,
            QStyle.SubControl.SC_ComboBoxEditField,
            widget,
        )
        needed = widget.fontMetrics().horizontalAdvance(widget.currentText())
        if widget.currentText() and needed > field.width():
            return f"text needs {needed} px, the field is {field.width()} px"
        return ""
    elif isinstance(widget, QAbstractButton):
        if not widget.text():
            return ""
    else:
        return ""
    hint = widget.sizeHint()
    if widget.width() < hint.width():
        return f"{widget.width()} px wide, its text needs {hint.width()}"
    if widget.height() < widget.minimumSizeHint().height():
        return f"{widget.height()} px high, needs {widget.minimumSizeHint().height()}"
    return ""


def _header_problems(header: QHeaderView) -> list[str]:
    model = header.model()
    if model is None:
        return []
    margin = header.style().pixelMetric(QStyle.PixelMetric.PM_HeaderMargin, None, header)
    fm = header.fontMetrics()
    horizontal = header.orientation() == Qt.Orientation.Horizontal
    count = model.columnCount() if horizontal else model.rowCount()
    problems = []
    for i in range(count):
        if header.isSectionHidden(i):
            continue
        text = model.headerData(i, header.orientation(), Qt.ItemDataRole.DisplayRole)
        if not text:
            continue
        lines = str(text).split("\n")
        needed = max(fm.horizontalAdvance(line) for line in lines) + 2 * margin
        have = header.sectionSize(i) if horizontal else header.width()
        if have < needed:
            problems.append(f"header {str(text)!r}: {have} px, its title needs {needed}")
    return problems


def _item_problems(table: QTableWidget) -> list[str]:
    """Cells whose text is wider than their column, with no tooltip holding it (the view
    elides such text: the tooltip is where the rest can be read)."""
    problems = []
    fm = table.fontMetrics()
    viewport = table.viewport().rect()
    for row in range(table.rowCount()):
        for col in range(table.columnCount()):
            item = table.item(row, col)
            if item is None or not item.text() or table.cellWidget(row, col) is not None:
                continue
            if not table.visualItemRect(item).intersects(viewport):
                continue
            needed = fm.horizontalAdvance(item.text()) + 8
            if table.columnWidth(col) < needed and item.text() not in item.toolTip():
                problems.append(f"cell ({row}, {col}) {item.text()!r} is cut, with no tooltip")
    return problems


def clipped_widgets(root: QWidget) -> list[str]:
    """One line per visible button, label, combo box, header or table cell whose text does
    not fit (a cell may be elided when its tooltip holds the whole text)."""
    problems = []
    for widget in [root, *root.findChildren(QWidget)]:
        if not widget.isVisible():
            continue
        # A scroll area's viewport covers it: what shows of a header is what shows of that.
        seen = widget.viewport() if isinstance(widget, QAbstractScrollArea) else widget
        if seen.visibleRegion().isEmpty():
            continue
        if isinstance(widget, QTableWidget):
            problems += [f"{_name(widget)}: {p}" for p in _item_problems(widget)]
        if isinstance(widget, QHeaderView):
            problems += [f"{_name(widget.parentWidget())}: {p}" for p in _header_problems(widget)]
            continue
        if not isinstance(widget, (QAbstractButton, QLabel, QComboBox)):
            continue
        why = _text_problem(widget) or _cut_by_parent(widget)
        if why:
            problems.append(f"{_name(widget)}: {why}")
    return problems


def _main(argv: list[str]) -> int:
    """Show the window at WIDTHxHEIGHT for a moment and print the widgets that do not fit."""
    import json
    import os
    import tempfile
    import time
    from pathlib import Path

    from PySide6.QtWidgets import QApplication

    from stewart_gui.app import build_window, dispose

    width, height = (int(v) for v in (argv[0] if argv else "1366x768").split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        if os.environ.get("QT_QPA_PLATFORM", "offscreen") == "offscreen":  # a screen that size
            screen = {"name": "s", "x": 0, "y": 0, "width": width, "height": height}
            config = Path(tmp) / "screen.json"
            config.write_text(json.dumps({"screens": [{**screen, "logicalDpi": 96, "dpr": 1}]}))
            os.environ["QT_QPA_PLATFORM"] = f"offscreen:configfile={config}"
        app = QApplication.instance() or QApplication([])
        window = build_window(tmp)
        window.resize(width, height)
        window.show()
        if window.welcome is not None:  # the first-run card covers part of the panes
            window.welcome.dismissed.emit(False)
        end = time.monotonic() + 1.5
        while time.monotonic() < end:  # (QApplication.quit() would close the window)
            app.processEvents()
            time.sleep(0.01)
        found = clipped_widgets(window)
        print("\n".join(found) or "nothing clipped")
        window.close()
        dispose(window)
    return 1 if found else 0


if __name__ == "__main__":
    import sys

    raise SystemExit(_main(sys.argv[1:]))
