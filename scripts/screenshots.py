"""Regenerate the README's screenshots of the real window, offscreen (no display needed).

    python scripts/screenshots.py            # writes docs/screenshots/*.png
    python scripts/screenshots.py --out DIR

The window runs on the simulator with fresh settings in a temporary folder: the ball starts in
a corner, the Fuzzy PD controller balances it, and each picture is grabbed from the live window.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _offscreen(size=(1920, 1200)) -> None:
    """Qt's offscreen platform on one screen large enough for the window."""
    if os.environ.get("QT_QPA_PLATFORM", "offscreen").startswith("offscreen"):
        config = Path(tempfile.gettempdir()) / "stewart-gui-screen.json"
        config.write_text(
            json.dumps(
                {
                    "screens": [
                        {
                            "name": "shot",
                            "x": 0,
                            "y": 0,
                            "width": size[0],
                            "height": size[1],
                            "logicalDpi": 96,
                            "logicalBaseDpi": 96,
                            "dpr": 1,
                        }
                    ]
                }
            )
        )
        os.environ["QT_QPA_PLATFORM"] = f"offscreen:configfile={config}"


def _spin(app, seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.002)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    args = parser.parse_args()
    _offscreen()
    sys.path.insert(0, str(ROOT))
    from PySide6.QtWidgets import QApplication

    from stewart_gui.app import build_window, dispose

    app = QApplication.instance() or QApplication([])
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as config:
        window = build_window(config)
        window.resize(1600, 1000)
        window.show()
        session = window.session
        _spin(app, 0.5)
        shots = {}
        # A laptop's screen, first run: the welcome card says what to do.
        window.resize(1366, 768)
        _spin(app, 1.0)
        shots["first-run-1366x768.png"] = window.grab()
        window.welcome.dismissed.emit(False)
        window.resize(1600, 1000)
        window.panes["dock_plots"].history_spin.setValue(8.0)
        session.place_ball(110.0, 95.0)
        session.start()
        _spin(app, 3.0)  # the ball is on its way to the centre
        shots["main-window.png"] = window.grab()
        for size in ((1366, 768), (1024, 700)):
            window.resize(*size)
            _spin(app, 1.0)
            shots[f"main-window-{size[0]}x{size[1]}.png"] = window.grab()
        window.resize(1600, 1000)
        _spin(app, 0.5)
        controller = window.panes["dock_controller"]
        controller.editor.tabs.setCurrentWidget(controller.editor.surface_page)
        _spin(app, 0.5)
        shots["controller-surface.png"] = window.docks["dock_controller"].grab()
        controller.editor.tabs.setCurrentIndex(1)  # rules and their firing, live
        _spin(app, 0.3)
        shots["controller-rules.png"] = window.docks["dock_controller"].grab()
        shots["plots.png"] = window.docks["dock_plots"].grab()
        camera = window.panes["dock_camera"]
        camera.stage_combo.setCurrentIndex(camera.stage_combo.findData("mask"))
        _spin(app, 0.3)
        shots["camera-mask.png"] = window.docks["dock_camera"].grab()
        camera.stage_combo.setCurrentIndex(0)
        session.stop()
        for name in ("dock_hsv", "dock_hardware", "dock_simulator"):
            window.docks[name].raise_()
        simulator = window.panes["dock_simulator"]
        simulator.start_combo.setCurrentIndex(0)  # the paper's four corners
        simulator.duration.setValue(10)
        simulator.run_experiment()
        while simulator.experiment_running:
            _spin(app, 0.2)
        for name, size in (
            ("simulator", (720, 620)),
            ("hsv", (620, 560)),
            ("hardware", (640, 560)),
        ):
            dock = window.docks[f"dock_{name}"]
            dock.setFloating(True)
            dock.resize(*size)
            dock.show()
            _spin(app, 0.4)
            shots[f"{name}.png"] = dock.grab()
            dock.setFloating(False)
        platform = window.panes["dock_platform"]
        window.docks["dock_platform"].raise_()
        platform.pose_sliders["roll"].setValue(60)
        platform.pose_sliders["pitch"].setValue(-40)
        _spin(app, 0.3)
        shots["platform.png"] = window.docks["dock_platform"].grab()
        window.close()
        dispose(window)
    for name, pixmap in shots.items():
        path = args.out / name
        pixmap.save(str(path), "PNG")
        print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
