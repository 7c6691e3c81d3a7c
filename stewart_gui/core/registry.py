"""One table per kind of choice: board kinds, frame sources, controllers, simulated balls.

Each entry holds the name stored in the settings, the label users see, and (where there is one)
the factory. Settings validate against these tables and the GUI lists its choices from them, so
adding a board kind, a source or a controller is one ``register`` call, not an edit of parallel
tables in several files. (The window's panes have their table beside the widgets, in
``widgets/panes.py``: the core never imports Qt.)

Board drivers register themselves (``core.boards.register_board`` fills :data:`BOARDS`);
controllers and sources are registered here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Entry:
    """One choice: ``name`` (as saved), ``label`` (as shown), ``factory`` (None: built elsewhere,
    or not yet imported: see ``module``), ``description`` (a tooltip), ``details`` (anything
    else the kind needs, e.g. a default baud)."""

    name: str
    label: str
    factory: Callable[..., Any] | None = None
    description: str = ""
    module: str = ""  # imported on first use of the factory (it registers the real one)
    details: dict = field(default_factory=dict)


class Registry:
    """An ordered table of :class:`Entry`, by name (the order is the order the GUI lists)."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._entries: dict[str, Entry] = {}

    def register(
        self,
        name: str,
        label: str | None = None,
        factory: Callable[..., Any] | None = None,
        *,
        description: str = "",
        module: str = "",
        **details: Any,
    ) -> Entry:
        """Add ``name`` (or replace it, keeping its place, label and description when not
        given)."""
        old = self._entries.get(name)
        entry = Entry(
            name,
            label or (old.label if old else name),
            factory,
            description or (old.description if old else ""),
            module,
            {**(old.details if old else {}), **details},
        )
        self._entries[name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a plug-in going away; tests)."""
        self._entries.pop(name, None)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[Entry]:
        return iter(list(self._entries.values()))

    def __len__(self) -> int:
        return len(self._entries)

    def names(self) -> list[str]:
        return list(self._entries)

    def choices(self) -> list[tuple[str, str]]:
        """(name, label) pairs in order, for a combo box."""
        return [(e.name, e.label) for e in self._entries.values()]

    def get(self, name: str) -> Entry:
        """The entry called ``name``; ValueError naming the known ones otherwise."""
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(self._entries) or "none"
            raise ValueError(f"unknown {self.what} {name!r}; known: {known}") from None

    def label(self, name: str) -> str:
        """The label of ``name`` (the name itself when unknown: a file path, say)."""
        entry = self._entries.get(name)
        return entry.label if entry else name

    def factory(self, name: str) -> Callable[..., Any]:
        """The factory of ``name``, importing its module first when it registers lazily."""
        entry = self.get(name)
        if entry.factory is None and entry.module:
            importlib.import_module(entry.module)
            entry = self.get(name)
        if entry.factory is None:
            raise ValueError(f"the {self.what} {name!r} has no factory")
        return entry.factory


#: Servo boards, by the kind saved in the settings (filled by ``core.boards``).
BOARDS = Registry("board kind")

#: Where frames come from.
SOURCES = Registry("frame source")
SOURCES.register("sim", "Simulator camera", description="the simulator's virtual camera")
SOURCES.register("camera", "Camera", description="a camera by index (or a stream URL)")
SOURCES.register("video", "Video file", description="a recorded video, played in a loop")

#: Controllers by name: "pid" and the shipped rule-set presets (a rule-set file is not listed:
#: its path is its name).
CONTROLLERS = Registry("controller")


def _controller(name: str) -> Callable[..., Any]:
    def build(**options: Any):
        from stewart_gui.core.control import make_controller

        return make_controller(name, **options)

    return build


for _name, _label, _description in (
    ("fuzzy1", "Fuzzy 1", "the paper's first rule set"),
    ("fuzzy2", "Fuzzy 2", "the paper's second rule set"),
    ("fuzzy3", "Fuzzy 3", "the paper's third rule set"),
    ("fuzzy-pd", "Fuzzy PD", "the paper's fuzzy PD"),
    ("tuned-pd", "Tuned PD", "the fuzzy PD tuned on the simulator"),
    ("sugeno-pd", "Sugeno PD", "a zero-order Sugeno version of the fuzzy PD"),
    ("pid", "PID", "the PID baseline (gains in the Controller pane)"),
):
    CONTROLLERS.register(_name, _label, _controller(_name), description=_description)
del _name, _label, _description


def controller_choices() -> list[tuple[str, str]]:
    """(name, label) of every controller the program ships: the rule-set presets (a shipped
    preset not registered here is listed by its file name), then PID."""
    from stewart_gui.core.fuzzy import preset_names

    for name in preset_names():
        if name not in CONTROLLERS:
            CONTROLLERS.register(name, name, _controller(name))
    choices = CONTROLLERS.choices()
    return [c for c in choices if c[0] != "pid"] + [c for c in choices if c[0] == "pid"]


def ball_choices() -> list[str]:
    """The simulated balls, by name (``core.sim.BALLS``)."""
    from stewart_gui.core.sim.plant import BALLS

    return list(BALLS)
