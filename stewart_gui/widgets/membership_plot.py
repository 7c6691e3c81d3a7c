"""One fuzzy variable's membership functions, reshaped by dragging their vertices.

Each term is a curve; each of its x-position parameters (a triangle's feet and peak, a
trapezoid's shoulders, a gaussian's centre) is a handle. Dragging a handle previews the new
shape; releasing it asks the editor to make the edit (``vertex_moved``), which the rule set may
refuse (the curve then returns to where it was). The live input value (or, for an output, the
aggregated set and the crisp output) is drawn on top.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Signal
from PySide6.QtWidgets import QWidget

from stewart_gui.widgets.style import TERM_COLOURS

_SAMPLES = 301
LABEL_Y = 1.55  # the term names hang from here, clear above the handles at μ = 1


def _colour(i: int) -> tuple[int, int, int]:
    return TERM_COLOURS[i % len(TERM_COLOURS)]


class MembershipPlot(pg.PlotWidget):
    """Plot of ``variable``'s terms with draggable vertex handles.

    Signals
    -------
    vertex_moved(term, index, x)
        The user released parameter ``index`` of ``term`` at ``x``.
    term_selected(term)
        The user clicked a term's curve or handle.
    """

    vertex_moved = Signal(str, int, float)
    term_selected = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent, background=(250, 250, 252))
        self.setObjectName("membership_plot")
        self.setMenuEnabled(False)
        self.hideButtons()
        self.showGrid(x=True, y=True, alpha=0.2)
        # Room above the peaks (μ = 1) for the term names, clear of the vertex handles.
        self.setYRange(-0.02, LABEL_Y + 0.02, padding=0)
        self.getPlotItem().getViewBox().setMouseEnabled(x=False, y=False)
        self.getAxis("left").setTicks([[(0, "0"), (0.5, "0.5"), (1, "1")]])
        self.setMinimumHeight(130)
        self._variable = None
        self.curves: dict[str, pg.PlotCurveItem] = {}
        self.handles: dict[tuple[str, int], pg.TargetItem] = {}
        self._labels: list[pg.TextItem] = []
        self.selected: str | None = None
        self.live_line = pg.InfiniteLine(angle=90, pen=pg.mkPen((220, 30, 30), width=2))
        self.live_line.setZValue(20)
        self.addItem(self.live_line)
        self.live_line.hide()
        self.aggregate = pg.PlotCurveItem(
            pen=pg.mkPen((40, 40, 40), width=1), brush=pg.mkBrush(60, 60, 60, 70), fillLevel=0
        )
        self.aggregate.setZValue(5)
        self.addItem(self.aggregate)

    # ----------------------------------------------------------------- public
    def set_variable(self, variable) -> None:
        """Draw ``variable`` (a ``core.fuzzy.Variable``), rebuilding curves and handles."""
        from stewart_gui.core.fuzzy.shapes import SHAPES

        self._variable = variable
        for item in [*self.curves.values(), *self.handles.values(), *self._labels]:
            self.removeItem(item)
        self.curves.clear()
        self.handles.clear()
        self._labels.clear()
        lo, hi = variable.range
        self._x = np.linspace(lo, hi, _SAMPLES)
        self.setXRange(lo, hi, padding=0.02)
        unit = f" ({variable.unit})" if variable.unit else ""
        self.setLabel("bottom", f"{variable.name}{unit}")
        for i, term in enumerate(variable.terms):
            colour = _colour(i)
            curve = pg.PlotCurveItem(pen=pg.mkPen(colour, width=2.5))
            curve.setClickable(True, width=8)
            curve.sigClicked.connect(lambda _c, _e, name=term.name: self._select(name))
            curve.setZValue(10)
            self.addItem(curve)
            self.curves[term.name] = curve
            label = pg.TextItem(term.name, color=colour, anchor=(0.5, 0.0))
            self.addItem(label)
            self._labels.append(label)
            for index in SHAPES[term.shape].position_params:
                handle = pg.TargetItem(
                    pos=(0, 0),
                    size=11,
                    symbol="s",
                    movable=True,
                    pen=pg.mkPen(colour, width=2),
                    brush=pg.mkBrush(255, 255, 255),
                )
                handle.setZValue(30)
                handle.setToolTip(
                    f"{term.name}: drag to move parameter {SHAPES[term.shape].param_names[index]}"
                )
                handle.sigPositionChanged.connect(
                    lambda h, name=term.name, k=index: self._on_handle_dragged(name, k, h)
                )
                handle.sigPositionChangeFinished.connect(
                    lambda h, name=term.name, k=index: self._on_handle_released(name, k, h)
                )
                self.addItem(handle)
                self.handles[(term.name, index)] = handle
            self._draw_term(term.name, list(term.params))
        self._restyle()

    def set_live_value(self, value: float | None) -> None:
        """Mark the live input value (None hides the mark)."""
        if value is None:
            self.live_line.hide()
        else:
            self.live_line.setValue(float(value))
            self.live_line.show()

    def set_aggregate(self, x: np.ndarray | None, mu: np.ndarray | None) -> None:
        """Show an output's aggregated fuzzy set (None hides it)."""
        if x is None or mu is None:
            self.aggregate.setData([], [])
        else:
            self.aggregate.setData(np.asarray(x, float), np.asarray(mu, float))

    # -------------------------------------------------------------- drawing
    def _draw_term(self, name: str, params: list[float]) -> None:
        from stewart_gui.core.fuzzy.shapes import SHAPES, evaluate_mf

        term = self._variable.term(name)
        y = evaluate_mf(term.shape, params, self._x)
        self.curves[name].setData(self._x, y)
        lo, hi = self._variable.range
        for index in SHAPES[term.shape].position_params:
            x = float(np.clip(params[index], lo, hi))
            mu = float(evaluate_mf(term.shape, params, np.array([params[index]]))[0])
            handle = self.handles[(name, index)]
            handle.blockSignals(True)
            handle.setPos(x, mu)
            handle.blockSignals(False)
        label = self._labels[self._variable.term_names().index(name)]
        i = int(np.argmax(y))
        x = float(np.clip(self._x[i], lo, hi))
        # A name at either end of the range is kept inside the plot rather than centred on it.
        edge = 0.04 * (hi - lo)
        label.setAnchor((0.0 if x <= lo + edge else 1.0 if x >= hi - edge else 0.5, 0.0))
        label.setPos(x, LABEL_Y)

    def _restyle(self) -> None:
        for i, (name, curve) in enumerate(self.curves.items()):
            width = 4.5 if name == self.selected else 2.5
            curve.setPen(pg.mkPen(_colour(i), width=width))

    def _select(self, name: str) -> None:
        self.selected = name
        self._restyle()
        self.term_selected.emit(name)

    # ---------------------------------------------------------------- drags
    def _dragged_params(self, name: str, index: int, x: float) -> list[float]:
        params = list(self._variable.term(name).params)
        params[index] = float(x)
        return params

    def _on_handle_dragged(self, name: str, index: int, handle) -> None:
        x = float(handle.pos().x())
        from stewart_gui.core.fuzzy.shapes import check_params

        params = self._dragged_params(name, index, x)
        if check_params(self._variable.term(name).shape, params) is None:
            self._draw_term(name, params)
        if self.selected != name:
            self._select(name)

    def _on_handle_released(self, name: str, index: int, handle) -> None:
        x = float(handle.pos().x())
        # The edit comes back through set_variable (accepted) or we redraw (refused).
        self.vertex_moved.emit(name, index, x)

    def redraw(self) -> None:
        """Draw the variable's current parameters again (after a refused edit)."""
        if self._variable is not None:
            for name in self.curves:
                self._draw_term(name, list(self._variable.term(name).params))
