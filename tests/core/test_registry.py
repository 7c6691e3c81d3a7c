"""One registry per kind: what settings accept, what open_board builds, what the GUI lists."""

from __future__ import annotations

import pytest

from stewart_gui.core.boards import BOARDS, open_board
from stewart_gui.core.registry import CONTROLLERS, SOURCES, Registry
from stewart_gui.core.station import board_choices, controller_choices, source_choices
from stewart_gui.settings import Settings


@pytest.fixture
def extra_board():
    """A board kind added by one register call (and removed after the test)."""
    from stewart_gui.core.sim.rig import SimRig

    BOARDS.register("bench-rig", "Bench rig", lambda port, baud=None, **kw: SimRig())
    yield "bench-rig"
    BOARDS.unregister("bench-rig")


def test_a_board_kind_registered_once_is_accepted_built_and_listed(extra_board):
    settings = Settings()
    settings.board.kind = extra_board
    assert settings.validate() == []  # the settings accept it
    assert open_board(extra_board, "sim://").connect().kind == "sim"  # the factory builds it
    assert (extra_board, "Bench rig") in board_choices()  # the GUI lists it


def test_an_unknown_kind_is_refused_by_the_settings_and_by_open_board():
    settings = Settings()
    settings.board.kind = "telepathy"
    settings.source.kind = "crystal ball"
    problems = settings.validate()
    assert settings.board.kind == "sim" and settings.source.kind == "sim"
    assert len(problems) == 2
    with pytest.raises(ValueError, match="unknown board kind 'telepathy'"):
        open_board("telepathy", "x")


def test_every_shipped_kind_is_listed_once_with_a_label():
    from stewart_gui.core.fuzzy import preset_names

    assert [n for n, _ in board_choices()] == ["sim", "firmware", "maestro", "ssc32"]
    assert [n for n, _ in source_choices()] == ["sim", "camera", "video"]
    names = [n for n, _ in controller_choices()]
    assert names[-1] == "pid" and set(preset_names()) <= set(names)
    assert len(names) == len(set(names))
    assert CONTROLLERS.label("fuzzy-pd") == "Fuzzy PD" and SOURCES.label("video") == "Video file"


def test_a_controller_entry_builds_the_controller_it_names():
    from stewart_gui.core.control import FuzzyController, PIDController

    assert isinstance(CONTROLLERS.factory("pid")(), PIDController)
    fuzzy = CONTROLLERS.factory("fuzzy-pd")()
    assert isinstance(fuzzy, FuzzyController) and fuzzy.name


def test_replacing_an_entry_keeps_its_place_and_label():
    r = Registry("thing")
    r.register("a", "Alpha")
    r.register("b", "Beta")
    r.register("a", factory=dict)
    assert r.choices() == [("a", "Alpha"), ("b", "Beta")] and r.factory("a") is dict
    with pytest.raises(ValueError, match="unknown thing 'c'; known: a, b"):
        r.get("c")
