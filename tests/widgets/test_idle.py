"""Idle cost: the camera preview slows when nothing moves and when nobody can see it."""

from __future__ import annotations

from PySide6.QtCore import QTimer

from stewart_gui.widgets.pacing import Pacer
from stewart_gui.widgets.style import on_screen


def test_a_pacer_slows_when_still_and_wakes_at_once():
    timer = QTimer()
    pacer = Pacer(timer, fast_ms=30, still_ms=250, unseen_ms=500, still_after=3)
    assert pacer.interval_ms == 30
    for _ in range(2):
        pacer.drew(changed=False)
    assert pacer.interval_ms == 30  # not yet: a short pause is not stillness
    pacer.drew(changed=False)
    assert pacer.interval_ms == 250
    pacer.drew(changed=True)
    assert pacer.interval_ms == 30
    pacer.unseen()
    assert pacer.interval_ms == 500
    pacer.drew(changed=False)  # back in view, still nothing new: stays slow
    assert pacer.interval_ms == 250
    pacer.wake()
    assert pacer.interval_ms == 30


def test_the_preview_slows_on_a_still_ball_and_speeds_up_when_it_is_moved(window, qtbot):
    pane = window.panes["dock_camera"]
    qtbot.waitUntil(lambda: window.session.last_frame is not None, timeout=5000)
    # The simulated ball lies still at the centre: after a moment the preview refreshes slowly.
    qtbot.waitUntil(lambda: pane.pacer.interval_ms == pane.pacer.still_ms, timeout=5000)
    window.session.place_ball(80.0, 60.0)
    assert pane.pacer.interval_ms == pane.pacer.fast_ms
    # ... and it is drawn where it now is before the preview slows down again.
    qtbot.waitUntil(
        lambda: pane.view.ball_px is not None and pane.view.ball_px[0] > 330, timeout=5000
    )


def test_a_minimised_window_is_not_on_screen(window, qtbot):
    pane = window.panes["dock_camera"]
    assert on_screen(pane)
    window.showMinimized()
    qtbot.waitUntil(lambda: not on_screen(pane), timeout=2000)
    refreshes = []
    original = pane.refresh
    pane.refresh = lambda: refreshes.append(1) or original()
    qtbot.waitUntil(lambda: pane.pacer.interval_ms == pane.pacer.unseen_ms, timeout=2000)
    assert refreshes == []
    window.showNormal()
    qtbot.waitUntil(lambda: on_screen(pane), timeout=2000)
