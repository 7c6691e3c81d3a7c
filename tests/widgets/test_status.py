"""Status that is always true: hints, rates, the link line, the experiment table."""

from __future__ import annotations

from PySide6.QtCore import Qt

from stewart_gui.widgets.simulator_pane import METRIC_COLUMNS

END = next(c for c, (key, _title) in enumerate(METRIC_COLUMNS) if key == "state")


def test_detect_plate_says_the_outline_is_detected_again(window, qtbot):
    pane = window.panes["dock_camera"]
    qtbot.mouseClick(pane.outline_button, Qt.MouseButton.LeftButton)  # edit by hand
    qtbot.mouseClick(pane.outline_button, Qt.MouseButton.LeftButton)  # done: fixed by hand
    assert "fixed by hand" in pane.hint.text()
    assert window.session.settings.plate_corners_px is not None
    qtbot.mouseClick(pane.auto_button, Qt.MouseButton.LeftButton)
    assert window.session.settings.plate_corners_px is None
    assert "fixed by hand" not in pane.hint.text() and "detected" in pane.hint.text()


def test_the_status_bar_gives_the_previews_rate_while_the_loop_is_stopped(window, qtbot):
    assert not window.session.running
    qtbot.waitUntil(lambda: window.session.last_frame is not None, timeout=5000)
    window._on_status_tick()
    qtbot.waitUntil(
        lambda: window._on_status_tick() or window.fps_label.text() != "preview — fps",
        timeout=5000,
    )
    text = window.fps_label.text()
    assert text.startswith("preview ") and "—" not in text
    assert float(text.split()[1]) > 0


def test_the_simulators_link_line_claims_no_acknowledgements(window, qtbot):
    pane = window.panes["dock_hardware"]
    line = pane.link_label.text()
    assert line.startswith("simulator") and "connected" in line
    assert "acked" not in line  # the simulator acknowledges nothing (only our firmware does)


def test_experiment_rows_come_as_each_run_ends_and_say_did_not_settle(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(0)  # four corners
    # One second from a corner ~110 mm out: no controller can bring the ball into the 10 mm
    # band and keep it there for the 1 s dwell the metric asks, so none may read "settled".
    pane.duration.setValue(1)
    assert pane.run_experiment()
    qtbot.waitUntil(lambda: pane.table.rowCount() >= 1, timeout=30000)
    rows_while_running = pane.table.rowCount() if pane.experiment_running else None
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=60000)
    assert pane.table.rowCount() == 4
    if rows_while_running is not None:  # (the first row came before the last run ended)
        assert rows_while_running < 4
    outcomes = {pane.table.item(r, END).text() for r in range(4)}
    assert all(o == "did not settle" or "lost" in o for o in outcomes), outcomes


def test_a_run_that_settles_says_so(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(1)  # one corner
    # Fuzzy PD brings the ball from a corner into the band in 2-3 s on the default simulator
    # (the paper's table: "settled"); 8 s leaves it the 1 s dwell several times over.
    pane.duration.setValue(8)
    assert pane.run_experiment()
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=60000)
    assert pane.table.item(0, END).text() == "settled"
