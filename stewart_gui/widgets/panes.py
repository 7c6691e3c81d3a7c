"""The panes the main window builds: one registry entry per pane, by dock objectName.

Each entry holds the dock's title, the pane's module and class (imported inside its factory, so a
pane needing a heavy module pays for it only when built) and whether it is built lazily (tabbed
behind another in the default layout: built when first shown). The window, its View menu and its
layout read this table; a new pane is one ``register_pane`` call.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from stewart_gui.core.registry import Entry, Registry

#: The window's panes, in the order they are built.
PANE_REGISTRY = Registry("pane")


def _factory(module: str, class_name: str) -> Callable:
    def build(session, parent):
        pane_class = getattr(importlib.import_module(f"stewart_gui.widgets.{module}"), class_name)
        return pane_class(parent, session=session)

    return build


def register_pane(name: str, title: str, module: str, class_name: str, *, lazy: bool) -> Entry:
    """Add the pane ``class_name`` from ``stewart_gui.widgets.<module>`` as dock ``name``."""
    return PANE_REGISTRY.register(
        name, title, _factory(module, class_name), module=module, lazy=lazy
    )


for _name, _title, _module, _class, _lazy in (
    ("dock_camera", "Camera", "camera_pane", "CameraPane", False),
    ("dock_hsv", "Colour (HSV)", "hsv_pane", "HsvPane", True),
    ("dock_controller", "Controller", "controller_pane", "ControllerPane", False),
    ("dock_plots", "Plots", "plots_pane", "PlotsPane", False),
    ("dock_platform", "Platform", "platform_pane", "PlatformPane", False),
    ("dock_hardware", "Hardware", "hardware_pane", "HardwarePane", True),
    ("dock_simulator", "Simulator", "simulator_pane", "SimulatorPane", True),
):
    register_pane(_name, _title, _module, _class, lazy=_lazy)
del _name, _title, _module, _class, _lazy


def default_factories() -> dict[str, Callable]:
    """objectName -> factory for every pane of the main window."""
    return {e.name: e.factory for e in PANE_REGISTRY if e.factory is not None}
