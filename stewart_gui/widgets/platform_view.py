"""A 2D drawing of the platform in its current pose: top view (x-y) and side view (x-z).

Base, horns, rods and plate are drawn from the geometry and the inverse kinematics of the pose
(no OpenGL: pyqtgraph 2D items only, so it runs offscreen and over remote desktops). A leg whose
pose is unreachable is drawn red and named in the caption.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, Qt
from PySide6.QtGui import QPolygonF
from PySide6.QtWidgets import QGraphicsPolygonItem, QLabel, QVBoxLayout, QWidget

from stewart_gui.widgets.style import SERVO_COLOURS

_BASE_PEN = pg.mkPen((140, 150, 165), width=2)
_PLATE_PEN = pg.mkPen((0, 190, 240), width=2)
_PLATE_BRUSH = pg.mkBrush(0, 190, 240, 40)
_ROD_PEN = pg.mkPen((200, 200, 200), width=1.5)
_BAD_PEN = pg.mkPen((230, 40, 40), width=3)


class PlatformView(QWidget):
    """Top and side views of the platform.

    Parameters
    ----------
    geometry : PlatformGeometry
        The platform to draw (:meth:`set_geometry` changes it).
    """

    def __init__(self, parent: QWidget | None = None, *, geometry) -> None:
        super().__init__(parent)
        self.setObjectName("platform_view")
        self._geometry = geometry
        self._pose = None
        self.last_result = None
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.canvas = pg.GraphicsLayoutWidget(self)
        self.canvas.setObjectName("platform_canvas")
        self.canvas.setBackground((30, 33, 38))
        self.canvas.setMinimumHeight(220)
        layout.addWidget(self.canvas, 1)
        self.caption = QLabel(self)
        self.caption.setObjectName("platform_caption")
        self.caption.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.caption.setWordWrap(True)  # a narrow pane: the servo angles go to a second line
        layout.addWidget(self.caption)

        self.top = self.canvas.addPlot(row=0, col=0, title="Top (x right, y up)")
        self.side = self.canvas.addPlot(row=0, col=1, title="Side (x right, z up)")
        self._items = {}
        for name, plot in (("top", self.top), ("side", self.side)):
            plot.setAspectLocked(True)
            plot.showGrid(x=True, y=True, alpha=0.15)
            plot.setMenuEnabled(False)
            plot.hideButtons()
            base = pg.PlotCurveItem(pen=_BASE_PEN)
            plot.addItem(base)
            plate = QGraphicsPolygonItem()
            plate.setPen(_PLATE_PEN)
            plate.setBrush(_PLATE_BRUSH)
            plot.addItem(plate)
            # Cheap items, few of them: this view redraws while the loop runs.
            horns = []
            for colour in SERVO_COLOURS:
                horns.append(pg.PlotCurveItem(pen=pg.mkPen(colour, width=4)))
                plot.addItem(horns[-1])
            rods = (
                pg.PlotCurveItem(pen=_ROD_PEN, connect="pairs"),
                pg.PlotCurveItem(pen=_BAD_PEN, connect="pairs"),
            )
            for item in rods:
                plot.addItem(item)
            joints = pg.ScatterPlotItem(size=6, brush=pg.mkBrush(230, 230, 230), pen=None)
            plot.addItem(joints)
            self._items[name] = (base, plate, horns, rods, joints)
        self.set_geometry(geometry)

    # ----------------------------------------------------------------- public
    @property
    def pose(self):
        return self._pose

    def set_geometry(self, geometry) -> None:
        """Draw another platform (the pose is kept)."""
        self._geometry = geometry
        self._fit_ranges()
        self.set_pose(self._pose)

    def _fit_ranges(self) -> None:
        g = self._geometry
        reach = max(g.base_radius, g.platform_radius) + g.horn_length
        top = g.home_height + g.horn_length
        for plot in (self.top, self.side):
            plot.disableAutoRange()
        self.top.setRange(xRange=(-reach, reach), yRange=(-reach, reach), padding=0.08)
        self.side.setRange(xRange=(-reach, reach), yRange=(-g.horn_length, top), padding=0.08)

    def set_pose(self, pose) -> None:
        """Draw the platform in ``pose`` (a ``Pose``; None for home)."""
        from stewart_gui.core.geometry import Pose
        from stewart_gui.core.kinematics import inverse_kinematics

        self._pose = pose if pose is not None else Pose()
        result = inverse_kinematics(self._geometry, self._pose)
        self.last_result = result
        self._draw(result)

    # ---------------------------------------------------------------- drawing
    def _draw(self, result) -> None:
        g = self._geometry
        base = np.asarray(g.base_joints, dtype=float)
        tips = np.asarray(result.horn_tips, dtype=float)
        plate = np.asarray(result.platform_points, dtype=float)
        bad = {f.leg for f in result.failures}
        for name, (a, b) in (("top", (0, 1)), ("side", (0, 2))):
            base_item, plate_item, horns, rods, joints = self._items[name]
            ring = np.vstack([base, base[:1]])
            base_item.setData(ring[:, a], ring[:, b])
            plate_item.setPolygon(QPolygonF([QPointF(p[a], p[b]) for p in plate]))
            segments = {True: [], False: []}
            for leg in range(6):
                ok = leg not in bad and bool(np.all(np.isfinite(tips[leg])))
                tip = tips[leg] if ok else base[leg]
                horns[leg].setData([base[leg, a], tip[a]], [base[leg, b], tip[b]])
                segments[ok] += [tip, plate[leg]]
            for item, ok in zip(rods, (True, False)):
                pts = np.array(segments[ok]).reshape(-1, 3)
                item.setData(pts[:, a], pts[:, b])
            if name == "top":
                points = np.vstack([base, plate])
                joints.setData(points[:, a], points[:, b])
        p = self._pose
        text = (
            f"roll {p.roll:+.1f}°  pitch {p.pitch:+.1f}°  yaw {p.yaw:+.1f}°  "
            f"z {p.z:+.1f} mm   servos "
            + " ".join(f"{round(a):+d}" for a in np.nan_to_num(result.servo_angles_deg))
            + "°"
        )
        if bad:
            reasons = "; ".join(f"leg {f.leg + 1}: {f.reason}" for f in result.failures)
            text = f"<span style='color:#e53935'>unreachable — {reasons}</span><br>{text}"
        self.caption.setText(text)
