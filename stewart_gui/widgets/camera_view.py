"""The live camera image with the vision overlays, and the clicks that calibrate from it.

Overlays: plate outline and corners, plate centre, ball circle and centroid, set point, error
vector (ball to set point) and a trail of recent ball positions. Mouse: left-click the ball to
learn its colour (shift-click adds to the sample), right-click to put the set point there; in
"edit outline" mode the plate's corners are handles to drag.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtWidgets import QWidget

from stewart_gui.widgets.style import BALL, ERROR, PLATE, SETPOINT, TRAIL


class CameraView(pg.GraphicsLayoutWidget):
    """Shows one image (BGR, or single-channel for masks) with overlays, in image pixels.

    Signals
    -------
    ball_clicked(x_px, y_px, additive)
        A left click on the image (``additive``: shift was held).
    setpoint_clicked(x_px, y_px)
        A right click on the image.
    corners_edited(list)
        The four plate corners [[x, y], ...] after the user dragged them.
    """

    ball_clicked = Signal(float, float, bool)
    setpoint_clicked = Signal(float, float)
    corners_edited = Signal(list)

    TRAIL_LENGTH = 90

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("camera_view")
        self.setBackground((20, 22, 26))
        self.view = self.addViewBox(lockAspect=True, invertY=True, enableMenu=False)
        self.view.setObjectName("camera_viewbox")
        self.image_item = pg.ImageItem(axisOrder="row-major")
        self.view.addItem(self.image_item)
        self._image_shape: tuple[int, int] | None = None

        self.plate_item = pg.PlotCurveItem(pen=pg.mkPen(PLATE, width=2))
        self.corner_item = pg.ScatterPlotItem(
            size=9, pen=pg.mkPen(PLATE, width=2), brush=pg.mkBrush(None), symbol="s"
        )
        self.centre_item = pg.ScatterPlotItem(size=14, pen=pg.mkPen(PLATE, width=2), symbol="+")
        self.trail_item = pg.PlotCurveItem(pen=pg.mkPen(TRAIL + (150,), width=1.5))
        self.ball_item = pg.PlotCurveItem(pen=pg.mkPen(BALL, width=2))
        self.centroid_item = pg.ScatterPlotItem(size=10, pen=pg.mkPen(BALL, width=2), symbol="x")
        self.error_item = pg.PlotCurveItem(pen=pg.mkPen(ERROR, width=2, style=Qt.PenStyle.DashLine))
        self.setpoint_item = pg.ScatterPlotItem(
            size=18, pen=pg.mkPen(SETPOINT, width=2), brush=pg.mkBrush(None), symbol="o"
        )
        for item in (
            self.plate_item,
            self.corner_item,
            self.centre_item,
            self.trail_item,
            self.ball_item,
            self.centroid_item,
            self.error_item,
            self.setpoint_item,
        ):
            self.view.addItem(item)
        self.label_item = pg.TextItem(
            color=(230, 230, 230), anchor=(0, 0), fill=pg.mkBrush(0, 0, 0, 140)
        )
        self.view.addItem(self.label_item)
        self._outline_roi: pg.PolyLineROI | None = None
        self._trail: deque[tuple[float, float]] = deque(maxlen=self.TRAIL_LENGTH)
        self._setpoint_px: tuple[float, float] | None = None
        self._last_points: dict[int, tuple] = {}
        self.ball_px: tuple[float, float] | None = None
        self.corners_px: np.ndarray | None = None
        self.scene().sigMouseClicked.connect(self._on_mouse_clicked)

    # ---------------------------------------------------------------- drawing
    def _set_points(self, item, xs, ys) -> None:
        """setData only when the points changed (scatter updates are not free)."""
        key = (tuple(np.round(xs, 2)), tuple(np.round(ys, 2)))
        if self._last_points.get(id(item)) != key:
            self._last_points[id(item)] = key
            item.setData(list(xs), list(ys))

    def set_image(self, image: np.ndarray) -> None:
        """Show ``image`` (H×W×3 BGR or H×W grey/mask), reusing the image item."""
        if image.ndim == 3:
            import cv2  # here, not at import: the window shows before OpenCV loads

            image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        if image.dtype == np.uint8:
            # 8-bit pixels go to the screen as they are: no levels means no rescaling pass.
            self.image_item.setLevels(None)
            self.image_item.setImage(image, autoLevels=False)
        else:
            self.image_item.setImage(image, autoLevels=True)
        shape = image.shape[:2]
        if shape != self._image_shape:
            self._image_shape = shape
            self.view.setRange(xRange=(0, shape[1]), yRange=(0, shape[0]), padding=0.01)

    def set_detection(
        self, *, ball_px=None, ball_radius_px=None, corners_px=None, centre_px=None, text: str = ""
    ) -> None:
        """Update the overlays from one detection (None hides that overlay)."""
        self.ball_px = None if ball_px is None else (float(ball_px[0]), float(ball_px[1]))
        if self.ball_px is not None:
            self._trail.append(self.ball_px)
            bx, by = self.ball_px
            r = float(ball_radius_px or 8.0)
            t = np.linspace(0, 2 * np.pi, 40)
            self.ball_item.setData(bx + r * np.cos(t), by + r * np.sin(t))
            self._set_points(self.centroid_item, [bx], [by])
        else:
            self.ball_item.setData([], [])
            self._set_points(self.centroid_item, [], [])
        trail = np.array(self._trail) if self._trail else np.empty((0, 2))
        self.trail_item.setData(trail[:, 0], trail[:, 1])
        if corners_px is not None and len(corners_px) >= 3:
            c = np.asarray(corners_px, dtype=float)
            self.corners_px = c
            ring = np.vstack([c, c[:1]])
            self.plate_item.setData(ring[:, 0], ring[:, 1])
            self._set_points(self.corner_item, c[:, 0], c[:, 1])
        else:
            self.plate_item.setData([], [])
            self._set_points(self.corner_item, [], [])
        if centre_px is not None:
            self._set_points(self.centre_item, [float(centre_px[0])], [float(centre_px[1])])
        else:
            self._set_points(self.centre_item, [], [])
        self._draw_error()
        self.label_item.setText(text)

    def set_setpoint_px(self, point: tuple[float, float] | None) -> None:
        self._setpoint_px = point
        if point is None:
            self._set_points(self.setpoint_item, [], [])
        else:
            self._set_points(self.setpoint_item, [point[0]], [point[1]])
        self._draw_error()

    def clear_trail(self) -> None:
        self._trail.clear()
        self.trail_item.setData([], [])

    def _draw_error(self) -> None:
        if self.ball_px is None or self._setpoint_px is None:
            self.error_item.setData([], [])
            return
        (bx, by), (sx, sy) = self.ball_px, self._setpoint_px
        self.error_item.setData([sx, bx], [sy, by])

    # ----------------------------------------------------- outline editing
    def begin_outline_edit(self) -> None:
        """Show the plate's corners as handles to drag (from the detected outline, or a box)."""
        if self._outline_roi is not None:
            return
        corners = self.corners_px
        if corners is None or len(corners) != 4:
            h, w = self._image_shape or (480, 640)
            corners = np.array(
                [[w * 0.2, h * 0.2], [w * 0.8, h * 0.2], [w * 0.8, h * 0.8], [w * 0.2, h * 0.8]]
            )
        self._outline_roi = pg.PolyLineROI(
            [list(map(float, p)) for p in corners],
            closed=True,
            pen=pg.mkPen(SETPOINT, width=2),
            movable=False,
            removable=False,
        )
        # Four corners, no more: a click on an edge must not add a fifth vertex.
        for segment in self._outline_roi.segments:
            segment.setAcceptedMouseButtons(Qt.MouseButton.NoButton)
        self._outline_roi.sigRegionChangeFinished.connect(self._on_outline_changed)
        self.view.addItem(self._outline_roi)

    def end_outline_edit(self) -> None:
        if self._outline_roi is not None:
            self.view.removeItem(self._outline_roi)
            self._outline_roi = None

    def outline_corners(self) -> list[list[float]] | None:
        """The four corners of the outline being edited, in image pixels."""
        if self._outline_roi is None:
            return None
        roi = self._outline_roi
        return [
            [float(p.x()), float(p.y())]
            for p in (roi.mapToParent(h.pos()) for h in roi.getHandles())
        ]

    def _on_outline_changed(self) -> None:
        corners = self.outline_corners()
        if corners is not None:
            self.corners_edited.emit(corners)

    # ----------------------------------------------------------------- mouse
    def image_point(self, scene_pos: QPointF) -> tuple[float, float] | None:
        """Image pixel under a scene position, or None outside the image."""
        if self._image_shape is None:
            return None
        p = self.view.mapSceneToView(scene_pos)
        h, w = self._image_shape
        if 0 <= p.x() < w and 0 <= p.y() < h:
            return float(p.x()), float(p.y())
        return None

    def _on_mouse_clicked(self, event) -> None:
        if self._outline_roi is not None:
            return
        point = self.image_point(event.scenePos())
        if point is None:
            return
        if event.button() == Qt.MouseButton.LeftButton:
            shift = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
            self.ball_clicked.emit(point[0], point[1], shift)
            event.accept()
        elif event.button() == Qt.MouseButton.RightButton:
            self.setpoint_clicked.emit(point[0], point[1])
            event.accept()
