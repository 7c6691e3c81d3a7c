"""The Qt-free station on the real simulator: devices, start/stop, E-STOP, board choices, edits."""

from __future__ import annotations

import time

import pytest

from stewart_gui.core.rig import HardwareRig, Rig, SimulatedRig
from stewart_gui.core.station import Station
from stewart_gui.settings import Settings


def _wait(predicate, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


@pytest.fixture
def station():
    st = Station(Settings())
    st.messages = []
    st.states = []
    st.message.connect(lambda text, _ms: st.messages.append(text))
    st.state_changed.connect(lambda state, reason: st.states.append((state, reason)))
    st.prepare()
    yield st
    st.shutdown()


def test_a_station_without_hardware_runs_on_the_simulator(station):
    # A bare station (CLI, experiments) keeps its loop in this process: the window's setting,
    # on by default, is the window's to apply.
    assert station.settings.loop_process and not station.loop_process
    assert isinstance(station.rig, SimulatedRig) and isinstance(station.rig, Rig)
    assert station.source is station.board is station.simulator
    assert station.state == "IDLE" and station.available
    # The simulator knows the plate's pose; at rest on a level plate it is level.
    pose = station.current_pose()
    assert pose is not None and abs(pose.roll) < 0.5 and abs(pose.pitch) < 0.5
    station.place_ball(80.0, -60.0)
    station.start()
    assert _wait(lambda: station.running and station.loop.ticks > 5)
    station.stop()
    assert station.state == "IDLE"


def test_restart_after_estop_is_running_and_says_so(station):
    station.start()
    assert _wait(lambda: station.running)
    station.estop()
    assert station.state == "E-STOP"
    assert station.messages[-1].startswith("E-STOP")
    station.start()
    assert _wait(lambda: station.running)
    assert station.states[-1][0] == "RUNNING"
    assert "Running again: the emergency stop is cleared" in station.messages
    station.stop()


def test_changing_the_board_while_running_is_refused_and_nothing_claims_a_connection(station):
    station.start()
    assert _wait(lambda: station.running)
    board = station.board
    assert station.configure_board("firmware", port="loop://") is False
    assert station.reconnect_board() is False
    assert station.board is board and station.settings.board.kind == "sim"
    assert station.running
    assert not any("Board connected" in m for m in station.messages)
    assert any("Stop the loop" in m for m in station.messages)
    station.stop()


def test_a_failed_connect_keeps_the_choice_and_the_simulator(station, tmp_path):
    sim = station.simulator
    station.place_ball(50.0, -40.0)
    missing = str(tmp_path / "ttyUSB7")
    assert station.configure_board("firmware", port=missing) is True  # set up, on the simulator
    assert station.settings.board.kind == "firmware" and station.settings.board.port == missing
    assert "board not connected" in station.fallbacks["board"]
    assert station.device_kind("board") == "sim"
    assert isinstance(station.rig, SimulatedRig)
    assert station.simulator is sim  # the same simulator: the ball is where it was put
    assert station.simulator.ball_mm == pytest.approx((50.0, -40.0), abs=0.5)


def test_a_real_driver_with_the_simulator_as_camera_is_a_hardware_rig(station):
    # Maestro's driver over pyserial's loop:// (it echoes; the driver only writes).
    assert station.configure_board("maestro", port="loop://")
    assert isinstance(station.rig, HardwareRig)
    assert station.source is station.simulator and station.board is not station.simulator
    assert station.rig.actual_pose() is None  # nothing measures a real plate
    assert station.rig.frame_rate_hz == station.settings.sim.fps
    assert station.rig.vision_hints()["camera_focal_px"] > 0


class _SetGain:
    """A rule-set edit command (the shape core/fuzzy/edits.py gives them)."""

    def __init__(self, variable: str, gain: float) -> None:
        self.variable, self.gain = variable, gain
        self.description = f"gain of {variable} = {gain}"

    def apply(self, ruleset) -> None:
        ruleset.set_gain(self.variable, self.gain)


def test_apply_edit_compiles_once_and_swaps_the_loop_controller(station):
    edited = []
    station.ruleset_edited.connect(edited.append)
    before = station.loop.controller
    edit = _SetGain("dx", 4.5)
    station.apply_edit(edit)
    after = station.loop.controller
    assert after is not before
    assert after.binding.inputs["dx"].gain == 4.5
    assert '"gain": 4.5' in station.settings.ruleset_json
    assert edited == [edit]


def test_a_refused_edit_changes_nothing(station):
    from stewart_gui.core.fuzzy import EditRefused

    before, saved = station.loop.controller, station.settings.ruleset_json
    with pytest.raises(EditRefused):
        station.apply_edit(_SetGain("dx", -1.0))
    assert station.loop.controller is before and station.settings.ruleset_json == saved
    assert station.ruleset.binding.inputs["dx"].gain == 3.0


def test_tuned_pd_runs_compensated_for_the_simulators_delay(station):
    from stewart_gui.core.control import CompensatedController

    station.set_controller("tuned-pd")
    c = station.make_controller()
    assert isinstance(c, CompensatedController)
    # one frame at 60 fps, stamped at capture: 1/60 + half a frame of waiting + 20 ms of lag
    assert c.delay_s == pytest.approx(1 / 60 + 0.5 / 60 + 0.02)
    assert c.compensation.stamp_lag_s == 0.0
    station.set_controller("fuzzy-pd")
    assert not isinstance(station.make_controller(), CompensatedController)
