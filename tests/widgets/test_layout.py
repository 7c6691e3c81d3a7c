"""The window on a laptop's screen: nothing cut, the panes where a user needs them."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QCoreApplication, QEvent
from PySide6.QtWidgets import (
    QApplication,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QTableWidget,
    QTabWidget,
    QWidget,
)

from stewart_gui.widgets.fit import clipped_widgets
from stewart_gui.widgets.reflow import ElidedLabel, FlowRow

LAPTOP_SIZES = [(1366, 768), (1024, 700)]


def _settle(qtbot) -> None:
    """Let the layouts run (they are posted events)."""
    for _ in range(3):
        QCoreApplication.sendPostedEvents(None, QEvent.Type.LayoutRequest)
        QApplication.processEvents()


def _scrolled(window, qtbot, view: str):
    """Yield ``view`` as it is, then once per page of every pane that scrolls (what is below
    the fold must fit as well)."""
    yield view
    for dock in window.docks.values():
        bar = dock.widget().verticalScrollBar()
        if dock.visibleRegion().isEmpty() or not bar.isVisible():
            continue
        for value in range(bar.pageStep(), bar.maximum() + bar.pageStep(), bar.pageStep()):
            bar.setValue(min(value, bar.maximum()))
            _settle(qtbot)
            yield f"{view}, {dock.objectName()} scrolled to {bar.value()}"
        bar.setValue(0)
        _settle(qtbot)


def _every_view(window, qtbot):
    """Yield once for every pane at the front of its tab group, every tab of every tab widget
    and every page of a pane that scrolls: all a user can bring into view."""
    for name in ["dock_platform", "dock_hardware", "dock_simulator"]:
        window.docks[name].raise_()
        qtbot.waitUntil(lambda n=name: n in window.panes)
        _settle(qtbot)
        yield from _scrolled(window, qtbot, name)
        for tabs in window.findChildren(QTabWidget):
            if tabs.visibleRegion().isEmpty():
                continue
            first = tabs.currentIndex()
            for i in range(tabs.count()):
                tabs.setCurrentIndex(i)
                _settle(qtbot)
                yield from _scrolled(window, qtbot, f"{name}, tab {tabs.tabText(i)!r}")
            tabs.setCurrentIndex(first)


@pytest.mark.parametrize("size", LAPTOP_SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_nothing_is_clipped_at_laptop_sizes(window, qtbot, size):
    window.resize(*size)
    qtbot.waitUntil(lambda: window.size().width() == size[0])
    qtbot.waitUntil(lambda: "dock_hsv" in window.panes)
    if window.welcome is not None:  # the first-run card (tested on its own) would cover panes
        window.welcome.dismissed.emit(False)
    problems = []
    for view in _every_view(window, qtbot):
        problems += [f"{view}: {p}" for p in clipped_widgets(window)]
    assert problems == [], "\n".join(problems)


@pytest.mark.parametrize("size", LAPTOP_SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_camera_and_colour_side_by_side_and_plots_readable(window, qtbot, size):
    from stewart_gui.widgets.plots_pane import PLOT_MIN_HEIGHT_PX

    window.resize(*size)
    _settle(qtbot)
    camera, colour = window.docks["dock_camera"], window.docks["dock_hsv"]
    assert colour not in window.tabifiedDockWidgets(camera)
    assert camera.isVisible() and colour.isVisible()
    assert not camera.visibleRegion().isEmpty() and not colour.visibleRegion().isEmpty()
    a, b = camera.geometry(), colour.geometry()
    assert a.right() < b.left() and a.top() == b.top()  # beside it, not above or behind
    plots = window.panes["dock_plots"]
    shown = [n for n in plots.shown_plots if n != "trajectory"]
    assert shown
    for name in shown:
        assert plots.plots[name].vb.height() >= PLOT_MIN_HEIGHT_PX * 0.6, name


def test_the_plots_shown_are_the_ones_picked_and_kept(qtbot, config_dir):
    from stewart_gui.app import build_window

    win = build_window(str(config_dir))
    qtbot.addWidget(win)
    win.show()
    plots = win.panes["dock_plots"]
    plots.show_plots(["servos", "timing"])
    assert plots.shown_plots == ["servos", "timing"]
    scene_items = set(plots.canvas.ci.items)
    assert plots.plots["servos"] in scene_items and plots.plots["error"] not in scene_items
    # The lowest plot carries the time axis' values and title; the one above does not.
    assert plots.plots["timing"].getAxis("bottom").style["showValues"]
    assert not plots.plots["servos"].getAxis("bottom").style["showValues"]
    win.close()
    again = build_window(str(config_dir))
    qtbot.addWidget(again)
    assert again.panes["dock_plots"].shown_plots == ["servos", "timing"]
    again.close()


def test_pause_becomes_resume(window):
    plots = window.panes["dock_plots"]
    plots.pause_button.click()
    assert plots.paused and plots.pause_button.text() == "Resume"
    plots.pause_button.click()
    assert not plots.paused and plots.pause_button.text() == "Pause"


# -- the measuring itself: it must see what a user sees --------------------------------------------


def _shown(qtbot, widget: QWidget, width: int, height: int = 120) -> None:
    qtbot.addWidget(widget)
    widget.resize(width, height)
    widget.show()
    qtbot.waitExposed(widget)
    _settle(qtbot)


def test_a_button_squeezed_below_its_text_is_reported(qtbot):
    box = QWidget()
    button = QPushButton("A rather long button text", box)
    button.setObjectName("squeezed")
    button.setGeometry(0, 0, button.sizeHint().width() // 2, button.sizeHint().height())
    _shown(qtbot, box, 400)
    assert [p for p in clipped_widgets(box) if p.startswith("squeezed")]
    button.resize(button.sizeHint())
    assert clipped_widgets(box) == []


def test_a_label_cut_by_its_parents_edge_is_reported(qtbot):
    box = QWidget()
    label = QLabel("Text that goes past the edge", box)
    label.setObjectName("cut")
    label.setGeometry(0, 0, label.sizeHint().width(), label.sizeHint().height())
    _shown(qtbot, box, label.sizeHint().width() // 2)
    found = clipped_widgets(box)
    assert found and "cut by its pane's edge" in found[0]


def test_a_header_narrower_than_its_title_is_reported(qtbot):
    table = QTableWidget(1, 2)
    table.setHorizontalHeaderLabels(["a long column title", "b"])
    table.horizontalHeader().setMinimumSectionSize(10)
    table.setColumnWidth(0, 30)
    _shown(qtbot, table, 300)
    assert any("a long column title" in p for p in clipped_widgets(table))
    table.resizeColumnsToContents()
    assert not any("a long column title" in p for p in clipped_widgets(table))


def test_an_elided_label_passes_only_with_the_whole_text_in_its_tooltip(qtbot):
    box = QWidget()
    text = "A status line far longer than the room it is given"
    label = ElidedLabel(text, box)
    label.setGeometry(0, 0, 80, 20)
    _shown(qtbot, box, 100)
    assert label.is_elided() and text in label.toolTip()
    assert clipped_widgets(box) == []
    label.resize(label.fontMetrics().horizontalAdvance(text) + 10, 20)
    assert not label.is_elided() and label.toolTip() == ""


def test_a_flow_row_wraps_instead_of_cutting(qtbot):
    box = QWidget()
    row = FlowRow()
    buttons = [QPushButton(f"Button number {i}", box) for i in range(5)]
    for b in buttons:
        row.addWidget(b)
    outer = QHBoxLayout(box)
    outer.addLayout(row)
    one_line = sum(b.sizeHint().width() for b in buttons)
    _shown(qtbot, box, one_line // 2, 200)
    assert clipped_widgets(box) == []
    tops = {b.geometry().top() for b in buttons}
    assert len(tops) >= 2  # more than one line
    for b in buttons:
        assert b.geometry().right() < box.width() and b.width() >= b.sizeHint().width()
    box.resize(one_line + 100, 200)
    _settle(qtbot)
    assert len({b.geometry().top() for b in buttons}) == 1


def test_a_cut_table_cell_passes_only_with_its_text_in_the_tooltip(qtbot):
    from PySide6.QtWidgets import QTableWidgetItem

    table = QTableWidget(1, 1)
    text = "IF x is ENG AND dx is ENG THEN roll is PNG"
    item = QTableWidgetItem(text)
    table.setItem(0, 0, item)
    table.setColumnWidth(0, 60)
    _shown(qtbot, table, 200)
    assert any("is cut" in p for p in clipped_widgets(table))
    item.setToolTip(text)
    assert clipped_widgets(table) == []


@pytest.mark.parametrize("size", LAPTOP_SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_term_names_clear_of_the_handles_and_inside_their_plot(window, qtbot, size):
    window.resize(*size)
    _settle(qtbot)
    editor = window.panes["dock_controller"].editor
    checked = 0
    for variable_editor in editor.variable_editors.values():
        plot = variable_editor.plot
        plot.grab()  # painted once: text items place themselves (fixed pixel size) as they paint
        for label in plot._labels:
            label.updateTextPos()
        view = plot.getPlotItem().getViewBox().sceneBoundingRect()
        handles = [h.sceneBoundingRect() for h in plot.handles.values()]
        for label in plot._labels:
            box = label.sceneBoundingRect()
            assert view.contains(box), label.toPlainText()  # not cut by the plot's edge
            assert not any(box.intersects(h) for h in handles), label.toPlainText()
            checked += 1
    assert checked >= 10  # the Fuzzy PD's inputs and outputs have five terms each
