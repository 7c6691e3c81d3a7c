"""The first-run welcome: a card, not a dialog; what to do first; dismissable for good."""

from __future__ import annotations

import json

from PySide6.QtWidgets import QApplication

from stewart_gui import settings as s
from stewart_gui.app import build_window
from stewart_gui.widgets.fit import clipped_widgets


def _open(qtbot, config_dir, size=(1024, 700)):
    win = build_window(str(config_dir))
    qtbot.addWidget(win)
    win.resize(*size)
    win.show()
    qtbot.waitExposed(win)
    return win


def test_the_first_run_shows_a_card_that_does_not_block_the_window(qtbot, config_dir):
    win = _open(qtbot, config_dir)
    card = win.welcome
    assert card is not None and card.isVisible()
    assert QApplication.activeModalWidget() is None  # not modal: the window is usable
    assert "corner" in card.text.text() and "Start" in card.text.text()
    assert "camera" in card.text.text().lower() and "colour" in card.text.text()
    # Inside the window, above the status bar, and nothing in it cut.
    qtbot.waitUntil(lambda: card.geometry().bottom() < win.statusBar().geometry().top())
    assert win.rect().contains(card.geometry())
    assert list(clipped_widgets(card)) == []
    # "Put the ball in a corner" does.
    qtbot.mouseClick(card.findChild(object, "button_welcome_corner"), _left())
    x, y = win.session.simulator.ball_mm
    assert abs(x) > 90 and abs(y) > 90
    win.close()


def test_got_it_hides_it_until_the_next_launch(qtbot, config_dir):
    win = _open(qtbot, config_dir)
    qtbot.mouseClick(win.welcome.findChild(object, "button_welcome_close"), _left())
    assert win.welcome is None
    win.close()
    again = _open(qtbot, config_dir)
    assert again.welcome is not None
    again.close()


def test_dont_show_again_is_kept_in_the_settings(qtbot, config_dir):
    win = _open(qtbot, config_dir)
    qtbot.mouseClick(win.welcome.findChild(object, "button_welcome_never"), _left())
    assert win.welcome is None
    saved = json.loads((config_dir / s.SETTINGS_FILE).read_text())
    assert saved["welcome_dismissed"] is True  # written at once, not only on a clean exit
    win.close()
    again = _open(qtbot, config_dir)
    assert again.welcome is None
    again.close()


def _left():
    from PySide6.QtCore import Qt

    return Qt.MouseButton.LeftButton
