"""Layout pieces for small screens: rows that wrap instead of being cut, labels that elide.

:class:`FlowRow` is a drop-in for a ``QHBoxLayout`` of buttons and fields: what does not fit on
one line goes to the next, so a narrow pane grows taller instead of cutting its last buttons.
:class:`ElidedLabel` is a one-line label that ends in "…" when it is short of room, with the whole
text in its tooltip.
"""

from __future__ import annotations

from PySide6.QtCore import QPoint, QRect, QSize, Qt
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import (
    QLabel,
    QLayout,
    QLayoutItem,
    QSizePolicy,
    QStyle,
    QWidget,
)


class FlowRow(QLayout):
    """Widgets left to right, wrapping onto more lines when the row is too narrow.

    ``addWidget(widget, stretch)`` and ``addStretch()`` take the same arguments as on a
    ``QHBoxLayout``; a widget with a stretch (or an expanding size policy) takes the room left on
    its line.
    """

    def __init__(self, parent: QWidget | None = None, spacing: int = 6) -> None:
        super().__init__(parent)
        self._items: list[QLayoutItem] = []
        self._stretch: list[int] = []
        self._pending_stretch = 0
        self.setContentsMargins(0, 0, 0, 0)
        self.setSpacing(spacing)

    # QHBoxLayout's vocabulary
    def addWidget(self, widget: QWidget, stretch: int = 0, alignment=None) -> None:
        self._pending_stretch = stretch
        super().addWidget(widget)  # Qt makes the item and hands it to addItem
        self._pending_stretch = 0

    def addStretch(self, stretch: int = 0) -> None:
        """Kept for QHBoxLayout's callers: lines are left-aligned anyway."""

    def addSpacing(self, size: int) -> None:
        """Kept for QHBoxLayout's callers: the row's spacing separates the widgets."""

    # QLayout's
    def addItem(self, item: QLayoutItem) -> None:
        self._items.append(item)
        self._stretch.append(self._pending_stretch)

    def count(self) -> int:
        return len(self._items)

    def itemAt(self, index: int) -> QLayoutItem | None:
        return self._items[index] if 0 <= index < len(self._items) else None

    def takeAt(self, index: int) -> QLayoutItem | None:
        if 0 <= index < len(self._items):
            self._stretch.pop(index)
            return self._items.pop(index)
        return None

    def expandingDirections(self) -> Qt.Orientation:
        return Qt.Orientation.Horizontal

    def hasHeightForWidth(self) -> bool:
        return True

    def heightForWidth(self, width: int) -> int:
        return self._arrange(QRect(0, 0, width, 0), apply=False)

    def setGeometry(self, rect: QRect) -> None:
        super().setGeometry(rect)
        self._arrange(rect, apply=True)

    def sizeHint(self) -> QSize:
        """One line of everything."""
        m = self.contentsMargins()
        shown = [i for i in self._items if not i.isEmpty()]
        width = sum(_hint(i).width() for i in shown) + self._gap() * max(0, len(shown) - 1)
        height = max((_hint(i).height() for i in shown), default=0)
        return QSize(width + m.left() + m.right(), height + m.top() + m.bottom())

    def minimumSize(self) -> QSize:
        """The widest widget: the row never needs more width than that."""
        m = self.contentsMargins()
        size = QSize()
        for item in self._items:
            if not item.isEmpty():
                size = size.expandedTo(item.minimumSize())
        return size + QSize(m.left() + m.right(), m.top() + m.bottom())

    def _gap(self) -> int:
        gap = self.spacing()
        if gap < 0:
            parent = self.parentWidget()
            style = parent.style() if parent else None
            gap = style.pixelMetric(QStyle.PixelMetric.PM_LayoutHorizontalSpacing) if style else 6
            gap = max(gap, 4)
        return gap

    def _lines(self, width: int) -> list[list[int]]:
        lines: list[list[int]] = [[]]
        used = 0
        for index, item in enumerate(self._items):
            if item.isEmpty():
                continue
            w = _hint(item).width()
            if lines[-1] and used + self._gap() + w > width:
                lines.append([])
                used = 0
            used += (self._gap() if lines[-1] else 0) + w
            lines[-1].append(index)
        return lines

    def _arrange(self, rect: QRect, *, apply: bool) -> int:
        m = self.contentsMargins()
        area = rect.adjusted(m.left(), m.top(), -m.right(), -m.bottom())
        y = area.y()
        gap = self._gap()
        for line in self._lines(area.width()):
            if not line:
                continue
            hints = [_hint(self._items[i]) for i in line]
            height = max(h.height() for h in hints)
            if apply:
                spare = area.width() - sum(h.width() for h in hints) - gap * (len(line) - 1)
                grow = [self._grows(i) for i in line]
                share = spare // sum(grow) if sum(grow) and spare > 0 else 0
                x = area.x()
                for i, hint, g in zip(line, hints, grow):
                    w = min(hint.width() + share * g, area.x() + area.width() - x)
                    item = self._items[i]
                    h = (
                        height
                        if item.expandingDirections() & Qt.Orientation.Vertical
                        else min(height, max(hint.height(), item.minimumSize().height()))
                    )
                    top = y + (height - h) // 2
                    item.setGeometry(QRect(QPoint(x, top), QSize(max(w, 0), h)))
                    x += w + gap
            y += height + gap
        return y - gap - area.y() + m.top() + m.bottom() if y > area.y() else m.top() + m.bottom()

    def _grows(self, index: int) -> int:
        if self._stretch[index]:
            return self._stretch[index]
        widget = self._items[index].widget()
        if widget is None:
            return 0
        policy = widget.sizePolicy().horizontalPolicy()
        return 1 if policy.value & QSizePolicy.PolicyFlag.ExpandFlag.value else 0


def _hint(item: QLayoutItem) -> QSize:
    """What an item asks for, never less than its minimum."""
    return item.sizeHint().expandedTo(item.minimumSize())


class ElidedLabel(QLabel):
    """A one-line label that shows as much of its text as fits, ending in "…", with the whole
    text in its tooltip. It asks for the width of its whole text but can be given less."""

    def __init__(self, text: str = "", parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._full = ""
        self._own_tip = ""
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.setMinimumWidth(40)
        self.setText(text)

    def full_text(self) -> str:
        return self._full

    def setText(self, text: str) -> None:
        self._full = text
        super().setText(text)
        self._update_tip()

    def setToolTip(self, tip: str) -> None:
        self._own_tip = tip
        self._update_tip()

    def is_elided(self) -> bool:
        return self.fontMetrics().horizontalAdvance(self._full) > self.contentsRect().width()

    def _update_tip(self) -> None:
        tip = self._own_tip
        if self.is_elided() and self._full not in tip:
            tip = f"{self._full}\n{tip}" if tip else self._full
        super().setToolTip(tip)

    def sizeHint(self):
        hint = super().sizeHint()
        hint.setWidth(min(hint.width(), self.fontMetrics().horizontalAdvance(self._full) + 8))
        return hint

    def minimumSizeHint(self):
        hint = super().minimumSizeHint()
        hint.setWidth(self.minimumWidth())
        return hint

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._update_tip()

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        rect = self.contentsRect()
        text = self.fontMetrics().elidedText(self._full, Qt.TextElideMode.ElideRight, rect.width())
        painter.setPen(self.palette().color(self.foregroundRole()))
        painter.drawText(rect, int(self.alignment()), text)
