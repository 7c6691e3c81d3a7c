"""MATLAB .fis import and export."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stewart_gui.core.fuzzy import compile_ruleset, load_preset, preset_names
from stewart_gui.core.fuzzy.fis import FisError, format_fis, parse_fis, read_fis, write_fis

DATA = Path(__file__).parent / "data"
TIPPER = DATA / "tipper.fis"
# Two real-world samples without a licence statement: read where they are, never copied here:
# ../shared/data/fis beside the checkout (or beside the folder of worktrees holding it).
ROOT = Path(__file__).resolve().parents[3]


def _shared(name: str) -> Path:
    for base in (ROOT.parent, ROOT.parent.parent):
        path = base / "shared" / "data" / "fis" / name
        if path.is_file():
            return path
    pytest.skip(f"{name} is not in ../shared/data/fis (not shipped: it carries no licence)")


@pytest.mark.parametrize(
    "service, food, published",
    [
        # MATLAB's evalfis documentation (mathworks.com/help/fuzzy/mamfis.evalfis.html)
        (2, 1, 7.0169),
        (4, 5, 14.4585),
        (7, 8, 20.3414),
        # the older evalfis page's example, also printed by R's FuzzyR port as 5.558586
        (1, 2, 5.5586),
    ],
)
def test_tipper_matches_published_matlab_evalfis_values(service, food, published):
    ev = compile_ruleset(read_fis(TIPPER))
    assert ev.evaluate({"service": service, "food": food})["tip"] == pytest.approx(
        published, abs=5e-5
    )


def _matlab_centroid(lo, hi, mu):
    """evalfis' centroid, written out: 101 samples, sum(x mu) / sum(mu)."""
    xs = [lo + (hi - lo) * j / 100 for j in range(101)]
    w = [mu(x) for x in xs]
    return sum(x * m for x, m in zip(xs, w)) / sum(w)


def _tri(a, b, c):
    return lambda x: max(
        0.0, min((x - a) / (b - a) if b > a else 1.0, (c - x) / (c - b) if c > b else 1.0)
    )


def test_ovens_fis_by_hand_where_only_the_first_rule_fires():
    # at (0, 0, 0) only rule 1 (very_cold, liquid, light -> short, medium_heat) fires, fully
    rs = read_fis(_shared("ovens.fis"))
    assert len(rs.rules) == 27 and [v.name for v in rs.outputs][1] == "heat_degree_(Celsius)"
    out = compile_ruleset(rs).evaluate({v.name: 0.0 for v in rs.inputs})
    assert out["duration_(Min)"] == pytest.approx(_matlab_centroid(0, 17, _tri(0, 0, 8)), abs=1e-12)
    assert out["heat_degree_(Celsius)"] == pytest.approx(135.0, abs=1e-9)  # symmetric term


def test_power_fis_by_hand_through_a_zmf_term():
    # medida_cuarto = 10 lies on zmf(5.778, 20)'s upper half: 1 - 2((10 - a)/(b - a))^2; with
    # personas = temperatura = 0 only rule 1 fires, at that strength, on 'baja'
    rs = read_fis(_shared("power.fis"))
    a, b = 5.778, 20.0
    strength = 1 - 2 * ((10 - a) / (b - a)) ** 2
    baja = _tri(-0.05417, 6.196, 12.45)
    expected = _matlab_centroid(0, 50, lambda x: min(strength, baja(x)))
    out = compile_ruleset(rs).evaluate({"medida_cuarto": 10.0, "personas": 0.0, "temperatura": 0.0})
    assert out["potencia"] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("source", ["tipper.fis", "ovens.fis", "power.fis", *preset_names()])
def test_round_trip_write_read_gives_the_same_outputs(source, tmp_path):
    if source == "tipper.fis":
        ruleset = read_fis(TIPPER)
    elif source.endswith(".fis"):
        ruleset = read_fis(_shared(source))
    else:
        ruleset = load_preset(source)
    path = tmp_path / "system.fis"
    write_fis(ruleset, path)
    again = read_fis(path)
    assert format_fis(again) == path.read_text()
    again.settings.output_samples = ruleset.settings.output_samples
    again.settings.semantics = ruleset.settings.semantics
    for v, w in zip(again.outputs, ruleset.outputs):
        v.default = w.default
    a, b = compile_ruleset(ruleset), compile_ruleset(again)
    rng = np.random.default_rng(3)
    for _ in range(50):
        point = {v.name: rng.uniform(*v.range) for v in ruleset.inputs}
        assert a.evaluate(point) == b.evaluate(point)


def test_not_and_or_and_weights_survive_the_round_trip():
    text = TIPPER.read_text().replace("2 0, 2 (1) : 1", "-2 0, 2 (0.5) : 1")
    rs = parse_fis(text)
    rule = rs.rules[1]
    assert rule.antecedents[0].negated and rule.weight == 0.5
    assert rs.rules[0].connective == "or"
    assert "-2 0, 2 (0.5) : 1" in format_fis(rs)


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda t: t.replace("Type='mamdani'", "Type='tsk'"), "line 3: Type must be"),
        (lambda t: t.replace("[1.5 5]", "[1.5 five]"), "line 19: expected numbers"),
        (lambda t: t.replace("'trimf',[10 15 20]", "'trimf',[20 15 10]"), "line 34: MF2 'average'"),
        (
            lambda t: t.replace("'trimf',[0 5 10]", "'wavymf',[0 5 10]"),
            "line 33: membership function 'wavymf'",
        ),
        (
            lambda t: t.replace("3 2, 3 (1) : 2", "3 7, 3 (1) : 2"),
            "line 40: input 'food' has 2 terms",
        ),
        (lambda t: t.replace("3 2, 3 (1) : 2", "3 2 (1) : 2"), "line 40: cannot read rule"),
        (lambda t: t.replace("NumRules=3", "NumRules=4"), "line 7: NumRules is 4"),
        (lambda t: t.replace("AndMethod='min'", "AndMethod='mymin'"), "line 8: AndMethod 'mymin'"),
        (lambda t: t.replace("2 0, 2 (1) : 1", "2 0, 2 (1) : 3"), "line 39: connection must be 1"),
        (lambda t: t.replace("NumMFs=2", "NumMFs=3"), "line 25: NumMFs=3 but \\[Input2\\] has 2"),
    ],
)
def test_malformed_fis_is_refused_with_line_and_reason(edit, expected):
    with pytest.raises(FisError, match=expected):
        parse_fis(edit(TIPPER.read_text()))


def test_windows_line_endings_and_a_byte_order_mark_are_read(tmp_path):
    path = tmp_path / "tipper.fis"
    path.write_bytes(b"\xef\xbb\xbf" + TIPPER.read_text().replace("\n", "\r\n").encode())
    assert compile_ruleset(read_fis(path)).evaluate({"service": 2, "food": 1})[
        "tip"
    ] == pytest.approx(7.0169, abs=5e-5)


def test_read_fis_names_the_file(tmp_path):
    path = tmp_path / "broken.fis"
    path.write_text("[System]\nType='mamdani'\n")
    with pytest.raises(FisError, match=r"broken.fis: line 1: \[System\] has no NumInputs"):
        read_fis(path)
