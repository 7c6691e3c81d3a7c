"""The first-run welcome: a small card over the window saying what to do first.

Not a dialog: the window works around it (Esc still stops the platform, every pane answers).
"Got it" hides it until the next launch, and so does its Start (which starts the loop);
"Don't show again" hides it for good (kept in the settings).
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QFrame, QLabel, QPushButton, QVBoxLayout, QWidget

from stewart_gui.widgets.reflow import FlowRow

WELCOME_TEXT = (
    "<b>Welcome.</b> The simulator stands in for the plate, ball, servos and camera: no hardware "
    "is needed to try it.<br><b>1.</b> Put the ball in a corner. <b>2.</b> Press <b>Start</b> "
    "(F5). <b>Esc</b> stops the platform at any time.<br><b>A real camera:</b> pick it in "
    "<i>Hardware</i>, click the ball in the <i>Camera</i> view to learn its colour (the mask is "
    "in <i>Colour</i>), check the plate's outline (<i>Detect plate</i>), enter the plate's side, "
    "then connect the servo board."
)
CARD_WIDTH_PX = 420


class WelcomeCard(QFrame):
    """The card. Signals: ``corner_asked`` (put the ball in a corner), ``start_asked``, and
    ``dismissed(forever)``."""

    corner_asked = Signal()
    start_asked = Signal()
    dismissed = Signal(bool)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("welcome_card")
        self.setFrameShape(QFrame.Shape.StyledPanel)
        self.setAutoFillBackground(True)
        self.setStyleSheet(
            "#welcome_card { background: #fffbe6; border: 1px solid #d9c77a; border-radius: 6px; }"
        )
        layout = QVBoxLayout(self)
        layout.setContentsMargins(12, 10, 12, 10)
        self.text = QLabel(WELCOME_TEXT, self)
        self.text.setObjectName("label_welcome")
        self.text.setWordWrap(True)
        self.text.setTextFormat(Qt.TextFormat.RichText)
        layout.addWidget(self.text)
        row = FlowRow()
        for text, name, slot in (
            ("Put the ball in a corner", "button_welcome_corner", self.corner_asked.emit),
            ("Start", "button_welcome_start", self.start_asked.emit),
            ("Got it", "button_welcome_close", lambda: self.dismissed.emit(False)),
            ("Don't show again", "button_welcome_never", lambda: self.dismissed.emit(True)),
        ):
            button = QPushButton(text, self)
            button.setObjectName(name)
            button.clicked.connect(slot)
            row.addWidget(button)
            if name == "button_welcome_start":
                self.start_button = button
        layout.addLayout(row)
        self._buttons = row

    def place(self, area) -> None:
        """Size to the text and sit in the bottom-right corner of ``area`` (a QRect in the
        parent's coordinates), inside it even when it is narrow."""
        width = min(CARD_WIDTH_PX, max(200, area.width() - 24))
        m = self.layout().contentsMargins()
        frame = 2 * self.frameWidth()
        inner = width - m.left() - m.right() - frame
        height = (
            self.text.heightForWidth(inner)
            + self.layout().spacing()
            + self._buttons.heightForWidth(inner)
            + m.top()
            + m.bottom()
            + frame
        )
        height = min(height, area.height() - 24)
        self.setGeometry(area.right() - width - 12, area.bottom() - height - 12, width, height)
        self.raise_()
