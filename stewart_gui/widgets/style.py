"""Colours and style sheets shared by the panes (one place, so the window looks of a piece)."""

from __future__ import annotations

STATE_COLOURS = {
    "IDLE": "#5f6b7a",
    "RUNNING": "#2e9d57",
    "FAULT": "#d48a0c",
    "E-STOP": "#c62828",
    "UNAVAILABLE": "#888888",
}

ESTOP_STYLE = (
    "QToolButton { background: #c62828; color: white; font-weight: bold; padding: 4px 16px;"
    " border-radius: 4px; border: 1px solid #8e0000; }"
    "QToolButton:hover { background: #e53935; }"
    "QToolButton:pressed { background: #8e0000; }"
)

# Overlay and plot colours (RGB tuples for pyqtgraph / QColor).
BALL = (255, 160, 0)
PLATE = (0, 200, 255)
SETPOINT = (80, 255, 80)
ERROR = (255, 70, 70)
TRAIL = (235, 150, 30)
AXIS_X = (230, 80, 80)
AXIS_Y = (80, 160, 240)
SERVO_COLOURS = [
    (230, 80, 80),
    (240, 160, 40),
    (220, 220, 60),
    (80, 200, 120),
    (80, 160, 240),
    (180, 110, 230),
]
TERM_COLOURS = [
    (66, 133, 244),
    (219, 68, 55),
    (244, 180, 0),
    (15, 157, 88),
    (171, 71, 188),
    (0, 172, 193),
    (255, 112, 67),
    (158, 157, 36),
    (92, 107, 192),
]


def on_screen(widget) -> bool:
    """True when some of ``widget`` can be seen: a pane in a dock tabbed behind another, or in a
    minimised window, is "visible" to Qt but has nothing on screen, and need not redraw."""
    if not widget.isVisible() or widget.window().isMinimized():
        return False
    handle = widget.window().windowHandle()
    if handle is not None and not handle.isExposed():
        return False
    return not widget.visibleRegion().isEmpty()
