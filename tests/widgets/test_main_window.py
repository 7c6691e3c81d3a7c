"""The main window: panes with stable names, E-stop on Esc, layout and settings kept."""

from __future__ import annotations

import dataclasses

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDockWidget

from stewart_gui import settings as s
from stewart_gui.app import build_window
from stewart_gui.widgets.main_window import PANES


def test_every_pane_is_a_named_dock(window):
    names = {d.objectName() for d in window.findChildren(QDockWidget)}
    assert names == {name for name, _t, _a in PANES}
    for name in (
        "action_start",
        "action_stop",
        "action_estop",
        "combo_source",
        "combo_board",
        "label_fps",
        "label_rate",
        "label_latency",
        "label_state",
        "button_start",
        "button_stop",
        "button_estop",
    ):
        assert window.findChild(object, name) is not None, name
    # Every button a user (or a test, or an accessibility tool) reaches has a stable name.
    from PySide6.QtWidgets import QAbstractButton

    for pane_name in ("dock_simulator", "dock_hardware"):
        pane = window.panes[pane_name]
        unnamed = [
            b.text() for b in pane.findChildren(QAbstractButton) if not b.objectName() and b.text()
        ]
        assert unnamed == [], (pane_name, unnamed)


def test_layout_and_settings_survive_a_restart(qtbot, config_dir):
    first = build_window(str(config_dir))
    qtbot.addWidget(first)
    first.show()
    qtbot.waitExposed(first)
    first.resize(1634, 1137)
    size = (first.width(), first.height())
    first.docks["dock_plots"].setFloating(True)
    first.docks["dock_simulator"].hide()
    first.session.settings.board.port = "loop://"  # a port that is there without hardware
    first.board_combo.setCurrentIndex(first.board_combo.findData("maestro"))
    first.board_combo.activated.emit(first.board_combo.currentIndex())
    first.close()
    assert (config_dir / s.SETTINGS_FILE).is_file() and (config_dir / s.LAYOUT_FILE).is_file()

    second = build_window(str(config_dir))
    qtbot.addWidget(second)
    second.show()
    qtbot.waitExposed(second)
    assert (second.width(), second.height()) == size
    assert second.docks["dock_plots"].isFloating()
    assert not second.docks["dock_simulator"].isVisible()
    assert second.board_combo.currentData() == "maestro"
    assert second.session.settings.board.kind == "maestro"
    second.close()


def test_unreadable_settings_open_on_defaults_with_a_message(qtbot, make_window, config_dir):
    config_dir.mkdir(parents=True)
    (config_dir / s.SETTINGS_FILE).write_text("{broken")
    win = make_window(config_dir)  # said after what the devices say, so it is not hidden
    assert "could not be read" in win.statusBar().currentMessage()
    # Defaults, except the ball's colour, learned from the simulator's camera on a first run.
    assert dataclasses.replace(win.session.settings, hsv_range=None) == s.Settings()
    win.close()


def test_esc_triggers_estop_from_any_pane(window, qtbot):
    hits = []
    window.action_estop.triggered.connect(lambda: hits.append(1))
    pane = window.docks["dock_controller"].widget()
    pane.setFocus()
    qtbot.keyClick(pane, Qt.Key.Key_Escape)
    assert hits == [1]


def test_launch_imports_no_heavy_modules(tmp_path):
    # scikit-fuzzy, scipy and matplotlib are for the bench and the experiments, not the window.
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys\nfrom PySide6.QtWidgets import QApplication\napp = QApplication([])\n"
        "from stewart_gui.app import dispose, show_window\n"
        f"w = show_window({str(tmp_path / 'cfg')!r})\napp.processEvents()\n"
        "print(sorted(m for m in ('skfuzzy', 'scipy', 'matplotlib', 'networkx') "
        "if m in sys.modules))\nw.close()\ndispose(w)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=Path(__file__).parents[2],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "QT_QPA_PLATFORM": "offscreen"},
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "[]"


def test_gui_command_help(cli):
    result = cli("gui", "--help")
    assert result.returncode == 0 and "--config" in result.stdout


def test_damaged_parts_of_the_settings_fall_back_with_messages(qtbot, make_window, config_dir):
    settings = s.Settings(
        controller="fuzzy2",
        ruleset_json="{ not a rule set",
        geometry_toml="[base]\nradius_mm = 'wide'\n",
        hsv_range={"h_min": 900},
    )
    s.save_settings(config_dir, settings)
    win = make_window(config_dir)
    text = "\n".join(win.messages)
    assert "Controller 'fuzzy2' not loaded" in text
    # Caught when the settings are read: reset to their defaults, with a message.
    assert "geometry_toml" in text and "is not usable" in text
    assert "hsv_range {'h_min': 900} is not usable" in text
    assert win.session.ruleset.name == "Fuzzy PD"
    assert win.session.geometry.base_radius > 0
    assert win.messages_button.menu().actions()
    win.close()


def test_gui_without_pyside6_says_so_in_one_line(tmp_path, monkeypatch):
    from tests.support import run_cli

    fake = tmp_path / "no_qt" / "PySide6"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named PySide6')\n")
    monkeypatch.setenv("PYTHONPATH", str(tmp_path / "no_qt"))  # shadows the real PySide6
    result = run_cli("gui", "--config", str(tmp_path / "cfg"))
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "PySide6 is missing" in lines[0]
