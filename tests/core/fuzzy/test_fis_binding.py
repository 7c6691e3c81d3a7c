"""A .fis written by us keeps the controller binding (in % comments) and gives the same
controller; a foreign .fis (no binding) follows the presets' sign convention."""

from __future__ import annotations

import random

import pytest

from stewart_gui.core.control import BallState, FuzzyController, make_controller
from stewart_gui.core.fuzzy import format_fis, load_preset, parse_fis, preset_names, write_fis
from stewart_gui.core.fuzzy.fis import FisError
from tests.support import run_cli

# the review's case first: 30 mm out, coming back at 60 mm/s
STATES = [BallState(0.0, 30.0, 0.0, -60.0, 0.0)] + [
    BallState(
        0.0, r.uniform(-140, 140), r.uniform(-140, 140), r.uniform(-500, 500), r.uniform(-500, 500)
    )
    for r in [random.Random(7)]
    for _ in range(30)
]
SETPOINTS = [(0.0, 0.0), (25.0, -40.0)]


@pytest.mark.parametrize("name", preset_names())
def test_preset_to_fis_gives_the_same_tilt_commands_as_the_preset(name, tmp_path):
    path = tmp_path / f"{name}.fis"
    write_fis(load_preset(name), path)
    preset, fis = make_controller(name), make_controller(path)
    preset = getattr(preset, "inner", preset)  # a .fis holds the rules, not tuned-pd's compensation
    for setpoint in SETPOINTS:
        for state in STATES:
            assert fis.update(state, setpoint, 0.01) == preset.update(state, setpoint, 0.01)


def test_the_reviews_case_keeps_its_sign_through_the_cli(tmp_path):
    path = tmp_path / "pd.fis"
    assert run_cli("fuzzy", "convert", "fuzzy-pd", str(path)).returncode == 0
    state = STATES[0]
    preset = make_controller("fuzzy-pd").update(state, (0, 0), 0.01)
    assert preset.pitch_deg > 0  # the rate gain 3 brakes the returning ball
    assert make_controller(path).update(state, (0, 0), 0.01) == preset


def _foreign(text: str) -> str:
    """The file as MATLAB sees it: comment lines dropped."""
    return "".join(line for line in text.splitlines(keepends=True) if not line.startswith("%"))


def test_matlab_sees_the_same_system_with_or_without_our_comments():
    rs = load_preset("fuzzy-pd")
    text = format_fis(rs)
    assert "% stewart-gui binding" in text
    bare = rs.copy()
    bare.binding = None
    bare.settings.semantics, bare.settings.output_samples = "matlab", 101
    for v in (*bare.inputs, *bare.outputs):
        v.unit, v.default = "", None
    assert format_fis(bare) == _foreign(text).lstrip("\n")


@pytest.mark.parametrize("name", ["fuzzy1", "fuzzy2", "fuzzy3"])  # presets with gains 1
def test_a_foreign_fis_gets_the_presets_binding_and_sign_convention(name):
    rs = load_preset(name)
    assert all(b.gain == 1.0 for b in rs.binding.inputs.values())
    foreign = parse_fis(_foreign(format_fis(rs)))
    assert foreign.binding is None
    foreign.settings.semantics = rs.settings.semantics  # MATLAB's sampling differs slightly
    foreign.settings.output_samples = rs.settings.output_samples
    guessed, preset = FuzzyController(foreign), make_controller(name)
    for state in STATES:
        assert guessed.update(state, (0, 0), 0.01) == preset.update(state, (0, 0), 0.01)


def test_a_foreign_pd_fis_pushes_the_ball_back_toward_the_centre():
    # docs/architecture.md: a ball at +x needs negative pitch, a ball at +y positive roll
    c = FuzzyController(parse_fis(_foreign(format_fis(load_preset("fuzzy-pd")))))
    at_x = c.update(BallState(0.0, 60.0, 0.0, 0.0, 0.0), (0, 0), 0.01)
    at_y = c.update(BallState(0.0, 0.0, 60.0, 0.0, 0.0), (0, 0), 0.01)
    assert at_x.pitch_deg < 0 and abs(at_x.roll_deg) < 1e-9
    assert at_y.roll_deg > 0 and abs(at_y.pitch_deg) < 1e-9


@pytest.mark.parametrize(
    "edit, expected",
    [
        (
            lambda t: t.replace('"gain": 3.0}', '"gain": 3.0'),
            r"line 3: '% stewart-gui binding' is not valid JSON",
        ),
        (
            lambda t: t.replace('"dx": {"signal"', '"dz": {"signal"'),
            r"line 3: binding names unknown input 'dz'",
        ),
        (
            lambda t: t.replace('"signal": "rate"', '"signal": 5'),
            r"line 3: binding.inputs.dx: missing or non-text 'signal'",
        ),
        (lambda t: t.replace('"skfuzzy"', '"octave"'), r"line 4: semantics must be one of"),
        (
            lambda t: t.replace('"output_samples": 201', '"and_op": "prod"'),
            r"line 4: unknown setting\(s\) and_op",
        ),
        (
            lambda t: t.replace('"roll": {"unit"', '"tilt": {"unit"'),
            r"line 5: no variable named 'tilt'",
        ),
        (
            lambda t: t.replace('"default": 0.0', '"default": 9.0'),
            r"line 5: roll: default 9.0 is outside",
        ),
        (
            lambda t: t.replace("% stewart-gui settings", "% stewart-gui binding"),
            r"line 4: unknown or repeated",
        ),
        (
            lambda t: t.replace("% stewart-gui settings", "% stewart-gui colour"),
            r"line 4: unknown or repeated",
        ),
    ],
)
def test_malformed_stewart_gui_lines_are_refused_with_line_and_reason(edit, expected):
    text = format_fis(load_preset("fuzzy-pd"))
    assert edit(text) != text
    with pytest.raises(FisError, match=expected):
        parse_fis(edit(text))
