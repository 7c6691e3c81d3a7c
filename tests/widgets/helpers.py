"""Helpers for the widget tests: ``from tests.widgets.helpers import SynthSource, drag_handle``.

(Fixtures stay in conftest.py; plain helpers live here, since ``from conftest import`` depends on
which conftest.py Python found first.)
"""

from __future__ import annotations


def drag_handle(qtbot, plot, term: str, index: int, x: float) -> None:
    """Drag a membership plot's vertex handle to data coordinate ``x`` with real mouse events."""
    import pyqtgraph as pg
    from PySide6.QtCore import QPoint, Qt

    handle = plot.handles[(term, index)]
    vb = plot.getPlotItem().getViewBox()
    start = plot.mapFromScene(vb.mapViewToScene(handle.pos()))
    end = plot.mapFromScene(vb.mapViewToScene(pg.Point(x, handle.pos().y())))
    viewport = plot.viewport()
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=start)
    for i in range(1, 7):
        p = start + (end - start) * (i / 6)
        qtbot.mouseMove(viewport, pos=QPoint(int(p.x()), int(p.y())))
    qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=end)


class SynthSource:
    """A FrameSource over really rendered frames (core.vision.synth): a ball at a known place."""

    name = "synthetic"

    def __init__(self, ball_mm=(40.0, -30.0), colour_bgr=None):
        from stewart_gui.core.vision import synth

        self.scene = synth.SynthScene(
            balls=[synth.SynthBall(*ball_mm, color_bgr=colour_bgr or synth.ORANGE_BGR)]
        )
        self.index = 0
        self.truth = None

    def open(self):
        return self

    def read(self):
        from stewart_gui.core.vision import synth

        frame = synth.render(self.scene)
        self.truth = frame
        self.index += 1
        return _Frame(frame.image_bgr, self.index / 30.0, self.index)

    def close(self):
        pass


class _Frame:
    def __init__(self, image_bgr, timestamp_s, index):
        self.image_bgr, self.timestamp_s, self.index = image_bgr, timestamp_s, index
