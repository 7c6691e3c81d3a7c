"""The window on the simulator with the loop running: balance, E-stop, faults, plots, panes.

The loop runs in its own process, as the app runs it; the tests that reach into the simulator's
servos, the loop's thread or its controller object are marked ``loop_in_process``."""

from __future__ import annotations

import csv
import time

import numpy as np
import pytest
from PySide6.QtCore import Qt


def _level_pulses(session):
    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics

    angles = inverse_kinematics(session.geometry, Pose()).servo_angles_deg
    return session.calibration.angles_to_pulses(angles).pulses_us


@pytest.fixture
def running(window, qtbot):
    session = window.session
    assert session.simulator is not None, "with no hardware the window starts on the simulator"
    assert "Simulator" in window.statusBar().currentMessage() or session.state == "IDLE"
    session.simulator.place_ball(90.0, -70.0)
    # (the loop's process places it; its shared status says so a moment later)
    qtbot.waitUntil(lambda: np.hypot(*session.simulator.ball_mm) > 100.0, timeout=5000)
    window.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=20000)
    return window


def test_window_balances_the_ball_on_the_simulator(running, qtbot):
    session = running.session
    # A few seconds of loop time later the ball rests near the set point (the centre).
    qtbot.waitUntil(lambda: np.hypot(*session.simulator.ball_mm) < 10.0, timeout=15000)
    assert session.state == "RUNNING"
    rates = session.rates()
    assert rates["loop_hz"] and rates["loop_hz"] > 20
    qtbot.waitUntil(
        lambda: "Hz" in running.rate_label.text() and "—" not in running.rate_label.text(),
        timeout=2000,
    )
    plots = running.panes["dock_plots"]
    assert plots.refresh()
    x, _y = plots.curves["error_x_mm"].getData()
    assert len(x) > 10 and x[-1] == pytest.approx(0.0)


@pytest.mark.loop_in_process
def test_escape_levels_the_platform_and_stops_the_loop(running, qtbot):
    session = running.session
    # Wait until the plate is tilting toward the far-off ball (servos take wall time to get there).
    qtbot.waitUntil(lambda: max(map(abs, session.simulator.tilt_deg)) > 0.2, timeout=5000)
    qtbot.keyClick(running.panes["dock_controller"], Qt.Key.Key_Escape)
    qtbot.waitUntil(lambda: session.state == "E-STOP", timeout=3000)
    assert not session.loop._thread.is_alive()
    # The last pulses sent are the level pose's, and the plate gets there.
    np.testing.assert_allclose(
        session.simulator.servos.command_deg,
        session.simulator.calibration.pulses_to_angles(_level_pulses(session)),
        atol=1e-6,
    )
    # The servos stop within their dead band of the level pose.
    dead_band = session.simulator.config.servo.dead_band_deg
    qtbot.waitUntil(
        lambda: (
            np.abs(session.simulator.servos.angles_deg - session.simulator.servos.command_deg).max()
            <= dead_band + 0.05
        ),
        timeout=5000,
    )
    assert running.state_label.text() == "E-STOP"
    assert running.action_start.isEnabled()


@pytest.mark.loop_in_process
def test_a_lost_board_faults_with_a_message_and_reconnecting_recovers(running, qtbot):
    session = running.session
    session.simulator.fail_board(True)  # the board is unplugged
    qtbot.waitUntil(lambda: session.state == "FAULT", timeout=3000)
    assert "board lost" in session.reason
    # The loop thread's state change reaches the window queued: wait for it, don't race it.
    qtbot.waitUntil(lambda: "FAULT" in running.statusBar().currentMessage(), timeout=3000)
    qtbot.waitUntil(lambda: "board lost" in running.reason_label.text(), timeout=3000)
    hardware = running.panes["dock_hardware"]
    hardware.connect_button.click()  # plugged back in: Connect
    assert "connected" in hardware.link_label.text()
    running.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=3000)
    qtbot.waitUntil(lambda: np.hypot(*session.simulator.ball_mm) < 15.0, timeout=15000)


def test_closing_the_window_stops_the_loop(running, qtbot):
    host = running.session.station._host  # the loop's process
    running.close()
    assert not host.alive and host._process.exitcode == 0  # ended when asked, not killed
    assert running.session.loop is None and running.session.board is None


def test_export_the_run_as_csv_and_png(running, qtbot, tmp_path):
    session = running.session
    qtbot.waitUntil(lambda: len(session.telemetry().get("t_s", [])) > 30, timeout=5000)
    session.stop()
    # The loop's process may still be sending its last rows: export once none came for 0.3 s.
    last = {"rows": -1, "since_s": 0.0}

    def settled() -> bool:
        rows = len(session.telemetry()["t_s"])
        if rows != last["rows"]:
            last.update(rows=rows, since_s=time.monotonic())
        return time.monotonic() - last["since_s"] >= 0.3

    qtbot.waitUntil(settled, timeout=5000)
    plots = running.panes["dock_plots"]
    rows = plots.export_csv(tmp_path / "run.csv")
    with open(tmp_path / "run.csv", newline="") as fh:
        table = list(csv.reader(fh))
    assert rows == len(table) - 1 == len(session.telemetry()["t_s"])
    assert {"t_s", "x_mm", "roll_cmd_deg", "servo5_deg"} <= set(table[0])
    assert plots.export_png(tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 1000


def test_pausing_the_plots_keeps_what_they_show(running, qtbot):
    plots = running.panes["dock_plots"]
    qtbot.waitUntil(plots.refresh, timeout=3000)
    plots.pause_button.setChecked(True)
    before = plots.curves["error_x_mm"].getData()[1].copy()
    n = len(running.session.telemetry()["t_s"])
    qtbot.waitUntil(lambda: len(running.session.telemetry()["t_s"]) > n + 20, timeout=3000)
    after = plots.curves["error_x_mm"].getData()[1]
    np.testing.assert_array_equal(before, after)


def test_the_editor_follows_the_live_operating_point(running, qtbot):
    editor = running.panes["dock_controller"].editor
    session = running.session
    qtbot.waitUntil(lambda: bool(session.controller_inputs()), timeout=3000)
    x_name = session.ruleset.inputs[0].name
    qtbot.waitUntil(lambda: editor.operating_point[x_name] != 0.0, timeout=3000)
    assert "now" in editor.variable_editors[x_name].value_label.text()


@pytest.mark.loop_in_process
def test_simulator_pane_places_the_ball_and_applies_rig_settings(window):
    pane = window.panes["dock_simulator"]
    pane.place_ball(-50.0, 60.0)
    assert window.session.simulator.ball_mm == pytest.approx((-50.0, 60.0), abs=0.5)
    pane.latency.setValue(3)
    pane.ball_combo.setCurrentText("steel")
    pane.ball_combo.activated.emit(pane.ball_combo.currentIndex())
    assert window.session.simulator.config.camera.latency_frames == 3
    assert window.session.simulator.plant.config.ball.name == "steel"
    assert window.session.settings.sim.ball == "steel"


def test_experiment_runs_headless_and_fills_the_table(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(1)  # one corner
    pane.duration.setValue(2)
    assert pane.run_experiment()
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=60000)
    assert pane.table.rowCount() == 1
    assert pane.table.item(0, 0).text().startswith("(")
    assert pane.progress.value() == pane.progress.maximum()
    assert "1 run(s) done" in pane.message.text()


def test_an_experiment_runs_on_the_chosen_rig_profile(window, qtbot):
    pane = window.panes["dock_simulator"]
    from stewart_gui.core.experiment import ExperimentConfig

    combo = pane.rig_combo
    combo.setCurrentIndex(combo.findData("webcam"))
    plan = window.session.experiment_plan([(60.0, 60.0)], duration_s=1.0, rig=combo.currentData())
    assert ExperimentConfig(**plan.config).profile().fps == 30.0  # the profile's, not the knobs'
    pane.start_combo.setCurrentIndex(1)
    pane.duration.setValue(2)
    assert pane.run_experiment()
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=60000)
    assert pane.table.rowCount() == 1


def test_progress_advances_within_a_run_and_cancel_stops_it(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(0)  # four corners
    pane.duration.setValue(60)
    assert pane.run_experiment()
    cancel = pane.findChild(type(pane.run_button), "button_cancel_experiment")
    assert cancel.isEnabled()
    # Part of the first run's simulated minute is done: the bar moved before any run finished.
    qtbot.waitUntil(lambda: 0 < pane.progress.value() and pane.table.rowCount() == 0, timeout=20000)
    cancel.click()
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=5000)
    assert "Cancelled" in pane.message.text()
    assert pane.table.rowCount() < 4
    assert pane.run_button.isEnabled() and not cancel.isEnabled()


def test_rows_come_as_each_run_ends_and_the_runs_done_stay_after_cancel(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(0)  # four corners
    pane.duration.setValue(8)
    assert pane.run_experiment()
    qtbot.waitUntil(lambda: pane.table.rowCount() >= 1, timeout=30000)
    assert pane.experiment_running  # a row before the end: the first run's
    pane.cancel_experiment()
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=5000)
    rows = pane.table.rowCount()
    assert 1 <= rows < 4
    assert f"Cancelled after {rows} of 4 run(s)" in pane.message.text()
    ending = pane.table.item(0, 1).text()
    assert ending in ("settled", "did not settle", "ball lost")  # what happened, never "ran"


def test_the_live_loop_keeps_running_while_an_experiment_runs_in_another_process(running, qtbot):
    import os

    pane = running.panes["dock_simulator"]
    session = running.session
    pane.start_combo.setCurrentIndex(1)  # one corner
    pane.duration.setValue(3)
    assert pane.run_experiment()
    job = session.station.job
    assert job.pid is not None and job.pid != os.getpid()  # its own interpreter
    ticks = session.loop.ticks
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=60000)
    assert pane.table.rowCount() == 1
    assert session.state == "RUNNING" and session.loop.ticks > ticks
    session.stop()


def test_closing_the_window_cancels_a_running_experiment(window, qtbot):
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(0)
    pane.duration.setValue(60)
    assert pane.run_experiment()
    job = pane._job
    qtbot.waitUntil(lambda: pane.progress.value() > 0, timeout=20000)
    window.close()
    assert not job.alive
    assert len(job.rows) < 4  # not run to the end: cancelled


def test_calibration_edits_apply_or_are_refused(window):
    hardware = window.panes["dock_hardware"]
    spin = hardware.cal_spins[(2, "trim_deg")]
    spin.setValue(3.5)
    assert window.session.calibration.servos[2].trim_deg == pytest.approx(3.5)
    assert window.session.settings.servo_calibration["trim_deg"][2] == pytest.approx(3.5)
    before = window.session.calibration.servos[0]
    hardware.cal_spins[(0, "min_us")].setValue(2000.0)  # above neutral 1500: impossible
    assert window.session.calibration.servos[0] == before
    assert "Not applied" in hardware.message.text()
    assert hardware.cal_spins[(0, "min_us")].value() == pytest.approx(before.min_us)


@pytest.mark.loop_in_process
def test_jogging_a_servo_moves_only_that_one(window):
    session = window.session
    hardware = window.panes["dock_hardware"]
    level = session.simulator.calibration.pulses_to_angles(_level_pulses(session))
    hardware.jog_servo.setValue(4)
    hardware.jog_slider.setValue(50)  # +5 degrees on servo 4
    commanded = session.simulator.servos.command_deg
    expected = level.copy()
    expected[3] += 5.0
    np.testing.assert_allclose(commanded, expected, atol=1e-6)
    hardware.findChild(type(hardware.connect_button), "button_level").click()
    np.testing.assert_allclose(session.simulator.servos.command_deg, level, atol=1e-6)


@pytest.mark.loop_in_process
def test_a_lost_camera_faults_with_a_message(running, qtbot):
    session = running.session
    session.simulator.fail_camera(True)  # the camera is unplugged
    qtbot.waitUntil(lambda: session.state == "FAULT", timeout=3000)
    assert "camera lost" in session.reason
    qtbot.waitUntil(lambda: "camera lost" in running.reason_label.text(), timeout=3000)
    session.simulator.fail_camera(False)
    running.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=3000)


@pytest.mark.loop_in_process
def test_an_edit_reaches_the_running_controller(running, qtbot):
    editor = running.panes["dock_controller"].editor
    loop = running.session.loop
    before = loop.controller
    assert editor.grid.set_cell("Z", "Z", "PPG")
    # The loop now runs a new controller built from the edited rule set.
    assert loop.controller is not before
    assert editor.grid.find("Z", "Z")[1] == "PPG"
    rule = next(
        r
        for r in loop.controller.ruleset.rules
        if {(c.variable, c.term) for c in r.antecedents} == {("x", "Z"), ("dx", "Z")}
    )
    assert rule.consequents[0].term == "PPG"
    editor.undo()
    rule = next(
        r
        for r in loop.controller.ruleset.rules
        if {(c.variable, c.term) for c in r.antecedents} == {("x", "Z"), ("dx", "Z")}
    )
    assert rule.consequents[0].term == "PC"


def test_finding_cameras_is_refused_while_the_loop_runs(running):
    hardware = running.panes["dock_hardware"]
    assert not hardware._on_find_cameras()
    assert "Stop the loop" in hardware.cameras_label.text()
    assert not hardware.finding_cameras


@pytest.mark.slow
@pytest.mark.loop_in_process
def test_tuning_from_the_pane_reports_each_evaluation_and_flies_the_result(
    window, qtbot, monkeypatch
):
    from stewart_gui.widgets import simulator_pane

    monkeypatch.setattr(simulator_pane, "TUNE_EVALUATIONS", 2)
    pane = window.panes["dock_simulator"]
    pane.start_combo.setCurrentIndex(3)  # tune the fuzzy PD
    pane.duration.setValue(1)
    assert pane.run_experiment()
    assert pane.table.horizontalHeaderItem(0).text() == "Evaluation"
    qtbot.waitUntil(lambda: not pane.experiment_running, timeout=120000)
    assert pane.table.rowCount() >= 1 and pane.table.item(0, 0).text() == "1"
    assert "best cost" in pane.message.text() and pane.use_tuned_button.isEnabled()
    before = window.session.loop.controller
    pane.use_tuned_button.click()
    assert window.session.ruleset.name.endswith("(tuned)")
    assert window.session.loop.controller is not before
