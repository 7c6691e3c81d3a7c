"""The first-run welcome: a card, not a dialog; what to do first; dismissable for good."""

from __future__ import annotations

import json

import numpy as np
from PySide6.QtWidgets import QApplication

from stewart_gui import settings as s
from stewart_gui.widgets.fit import clipped_widgets

LAPTOP = (1024, 700)


def test_the_first_run_shows_a_card_that_does_not_block_the_window(qtbot, make_window, config_dir):
    win = make_window(config_dir, LAPTOP)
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
    qtbot.waitUntil(lambda: min(map(abs, win.session.simulator.ball_mm)) > 90)
    win.close()


def test_start_in_the_card_starts_the_loop_and_dismisses_it_for_this_launch(
    qtbot, make_window, config_dir
):
    win = make_window(config_dir, LAPTOP)
    qtbot.mouseClick(win.welcome.findChild(object, "button_welcome_start"), _left())
    assert win.welcome is None  # the plots are seen at once
    qtbot.waitUntil(lambda: win.session.running, timeout=10000)
    qtbot.waitUntil(lambda: np.hypot(*win.session.simulator.ball_mm) < 10.0, timeout=15000)
    win.session.stop()
    assert not win.session.settings.welcome_dismissed  # only for this launch
    win.close()
    again = make_window(config_dir, LAPTOP)
    assert again.welcome is not None
    again.close()


def test_the_cards_start_waits_for_the_loop_process_as_the_toolbars_does(qtbot, config_dir):
    from stewart_gui.app import show_window

    win = show_window(str(config_dir))
    qtbot.addWidget(win)
    assert win.session.state == "UNAVAILABLE"  # its process is still starting
    assert not win.welcome.start_button.isEnabled() and not win.action_start.isEnabled()
    qtbot.waitUntil(win.action_start.isEnabled, timeout=30000)
    assert win.welcome.start_button.isEnabled()
    win.close()


def test_got_it_hides_it_until_the_next_launch(qtbot, make_window, config_dir):
    win = make_window(config_dir, LAPTOP)
    qtbot.mouseClick(win.welcome.findChild(object, "button_welcome_close"), _left())
    assert win.welcome is None
    win.close()
    again = make_window(config_dir, LAPTOP)
    assert again.welcome is not None
    again.close()


def test_dont_show_again_is_kept_in_the_settings(qtbot, make_window, config_dir):
    win = make_window(config_dir, LAPTOP)
    qtbot.mouseClick(win.welcome.findChild(object, "button_welcome_never"), _left())
    assert win.welcome is None
    saved = json.loads((config_dir / s.SETTINGS_FILE).read_text())
    assert saved["welcome_dismissed"] is True  # written at once, not only on a clean exit
    win.close()
    again = make_window(config_dir, LAPTOP)
    assert again.welcome is None
    again.close()


def _left():
    from PySide6.QtCore import Qt

    return Qt.MouseButton.LeftButton
