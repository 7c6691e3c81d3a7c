"""Edit command objects: all-or-nothing, exact inverses, names that round-trip or are refused,
and a coverage check bounded for many inputs."""

from __future__ import annotations

import copy
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_gui.core.fuzzy import (
    Clause,
    Consequent,
    EditRefused,
    InferenceSettings,
    Rule,
    RuleSet,
    Term,
    Variable,
    load_preset,
)
from stewart_gui.core.fuzzy import edits as E
from stewart_gui.core.fuzzy.fis import format_fis, parse_fis
from stewart_gui.core.fuzzy.model import MAX_COVERAGE_POINTS, name_problem
from stewart_gui.core.fuzzy.shapes import SHAPES

EDITS = [
    lambda: E.SetParams("x", "Z", [-30.0, 0.0, 30.0]),
    lambda: E.SetParams("x", "Z", [5.0, 10.0], "gaussian"),
    lambda: E.MoveVertex("x", "Z", 1, 4.5),
    lambda: E.SetRange("x", -70.0, 70.0),
    lambda: E.AddTerm("x", Term("W", "bell", [10.0, 2.0, 5.0]), 1),
    lambda: E.RenameTerm("x", "Z", "ZE"),
    lambda: E.AddRule(Rule([Clause("x", "Z", True)], [Consequent("roll", "PC")], weight=0.5), 0),
    lambda: E.RemoveRule(2),
    lambda: E.ReplaceRule(1, Rule([Clause("x", "ENP")], [Consequent("roll", "PC")])),
    lambda: E.SetRuleWeight(0, 0.25),
    lambda: E.SetGain("dx", 0.5),
    lambda: E.SetSetting("and_op", "prod"),
    lambda: E.SetDefault("roll", 1.0),
    lambda: E.SetBinding(None),
]


def _pd() -> RuleSet:
    return load_preset("fuzzy-pd")


def test_the_preset_has_what_the_edits_name():
    rs = _pd()
    assert rs.variable("x").term_names()[:1] and "Z" in rs.variable("x").term_names()
    assert rs.binding is not None and "dx" in rs.binding.inputs


@pytest.mark.parametrize("make", EDITS, ids=lambda f: f().description)
def test_apply_then_inverse_restores_exactly_and_redo_repeats(make):
    rs = _pd()
    before = rs.to_dict()
    edit = make()
    seen = []
    rs.changed.connect(seen.append)
    edit.apply(rs)
    after = rs.to_dict()
    assert after != before
    undo = edit.inverse()
    undo.apply(rs)
    assert rs.to_dict() == before
    again = undo.inverse()  # redo
    again.apply(rs)
    assert rs.to_dict() == after
    assert seen[0] == edit.description and len(seen) == 3


def test_inverse_before_apply_is_an_error():
    with pytest.raises(RuntimeError, match="not been applied"):
        E.SetRange("x", 0, 1).inverse()


@pytest.mark.parametrize(
    "edit, reason",
    [
        (E.SetParams("x", "Z", ["a", 0, 1]), "must be a number"),
        (E.SetParams("x", "Z", [math.nan, 0, 1]), "must be finite"),
        (E.SetParams("x", "Z", [30, 0, -30]), "out of order"),
        (E.MoveVertex("x", "Z", 7, 1.0), "has no parameter 7"),
        (E.SetRange("x", 5, -5), "range"),
        (E.AddTerm("x", Term("a\nb", "triangle", [0, 1, 2])), "line breaks"),
        (E.AddTerm("x", Term("it's", "triangle", [0, 1, 2])), "quote"),
        (E.RenameTerm("x", "Z", " Z"), "space"),
        (E.RenameTerm("x", "Z", "ENP"), "already has"),
        (E.RemoveTerm("x", "Z"), "used by rule"),
        (E.AddRule(Rule([Clause("x", "nope")], [Consequent("roll", "PC")])), "unknown term"),
        (E.RemoveRule(999), "no rule 1000"),
        (E.SetRuleWeight(0, 1.5), "in \\[0, 1\\]"),
        (E.SetGain("dx", -1.0), "positive"),
        (E.SetSetting("nonsense", 1), "no inference setting"),
        (E.SetSetting("defuzzification", "wtaver"), "defuzzification must be one of"),
        (E.SetDefault("x", 1.0), "only outputs"),
    ],
)
def test_refused_edits_leave_the_rule_set_exactly_as_it_was(edit, reason):
    rs = _pd()
    before = copy.deepcopy(rs.to_dict())
    with pytest.raises(EditRefused, match=reason):
        edit.apply(rs)
    assert rs.to_dict() == before


def _names_ruleset() -> RuleSet:
    return RuleSet(
        "names",
        [
            Variable(
                "x",
                (0.0, 1.0),
                [Term("a", "triangle", [0, 0, 1]), Term("b", "triangle", [0, 1, 1])],
            )
        ],
        [Variable("u", (0.0, 1.0), [Term("c", "triangle", [0, 0.5, 1])])],
        [Rule([Clause("x", "a")], [Consequent("u", "c")])],
    )


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=70))
def test_every_name_the_editor_accepts_round_trips_or_is_refused_when_typed(name):
    rs = _names_ruleset()
    try:
        E.RenameTerm("x", "a", name).apply(rs)
    except EditRefused:
        assert name_problem(name) is not None or name == "b"
        return
    again = parse_fis(format_fis(rs))
    assert again.variable("x").term_names() == [name, "b"]
    assert again.rules[0].antecedents[0].term == name
    assert RuleSet.from_json(rs.to_json()).to_dict() == rs.to_dict()


@pytest.mark.parametrize("shape", list(SHAPES))
def test_every_shape_has_valid_defaults_that_round_trip(shape):
    rs = _names_ruleset()
    params = SHAPES[shape].default_params(0.2, 0.8)
    E.AddTerm("x", Term("new", shape, params)).apply(rs)
    again = parse_fis(format_fis(rs))
    assert again.variable("x").term("new").params == params
    assert RuleSet.from_json(rs.to_json()).to_dict() == rs.to_dict()


def _many_inputs(n: int) -> RuleSet:
    """n inputs with two terms each; one rule per input on its low term (a gap where all are
    high)."""
    ins = [
        Variable(
            f"i{k}",
            (0.0, 1.0),
            [Term("lo", "triangle", [-1.0, 0.0, 0.6]), Term("hi", "triangle", [0.4, 1.0, 2.0])],
        )
        for k in range(n)
    ]
    out = Variable("u", (-1.0, 1.0), [Term("z", "triangle", [-1.0, 0.0, 1.0])])
    rules = [Rule([Clause(f"i{k}", "lo")], [Consequent("u", "z")]) for k in range(n)]
    return RuleSet("many", ins, [out], rules, InferenceSettings())


@pytest.mark.parametrize("n", [2, 9, 12, 20])
def test_coverage_check_is_bounded_for_many_inputs(n):
    rs = _many_inputs(n)
    gaps = rs.coverage_gaps()
    if n <= 12:  # a grid, or random points plus every corner of the input box
        assert gaps, "the corner where every input is high has no rule"
    assert sum(g.samples for g in gaps) <= MAX_COVERAGE_POINTS
    for g in gaps:
        assert all(lo >= 0.6 - 1e-9 for lo, _ in g.box.values())
    assert [i.code for i in rs.validate()] == ["coverage-gap"] * len(gaps)


def _random_edit(rs: RuleSet, data) -> E.Edit:
    """An edit as the editor makes them, with random arguments."""
    var = data.draw(st.sampled_from([*rs.inputs, *rs.outputs]), label="variable")
    term = data.draw(st.sampled_from(var.terms), label="term")
    lo, hi = var.range
    x = st.floats(lo - (hi - lo), hi + (hi - lo), allow_nan=False)
    kind = data.draw(st.integers(0, 7), label="kind")
    if kind == 0 and term.shape not in ("constant", "linear"):
        return E.MoveVertex(
            var.name, term.name, data.draw(st.integers(0, len(term.params) - 1)), data.draw(x)
        )
    if kind == 1:
        params = [p + data.draw(st.floats(-1, 1, allow_nan=False)) for p in term.params]
        return E.SetParams(var.name, term.name, params)
    if kind == 2:
        return E.SetRange(
            var.name, lo - data.draw(st.floats(0, 10)), hi + data.draw(st.floats(0, 10))
        )
    if kind == 3:
        return E.RenameTerm(var.name, term.name, data.draw(st.text(min_size=1, max_size=8)))
    if kind == 4 and rs.rules:
        return E.SetRuleWeight(
            data.draw(st.integers(0, len(rs.rules) - 1)), data.draw(st.floats(0, 1))
        )
    if kind == 5:
        ins = data.draw(
            st.lists(
                st.sampled_from(rs.inputs),
                min_size=1,
                max_size=len(rs.inputs),
                unique_by=lambda v: v.name,
            )
        )
        clauses = [
            Clause(v.name, data.draw(st.sampled_from(v.term_names())), data.draw(st.booleans()))
            for v in ins
        ]
        outs = data.draw(
            st.lists(st.sampled_from(rs.outputs), min_size=1, unique_by=lambda v: v.name)
        )
        cons = [Consequent(v.name, data.draw(st.sampled_from(v.term_names()))) for v in outs]
        rule = Rule(
            clauses, cons, data.draw(st.sampled_from(["and", "or"])), data.draw(st.floats(0, 1))
        )
        return E.AddRule(rule, data.draw(st.integers(0, len(rs.rules))))
    if kind == 6 and rs.rules:
        return E.RemoveRule(data.draw(st.integers(0, len(rs.rules) - 1)))
    if rs.binding is not None:
        return E.SetGain(
            data.draw(st.sampled_from(sorted(rs.binding.inputs))), data.draw(st.floats(0.01, 10))
        )
    return E.SetSetting("and_op", data.draw(st.sampled_from(["min", "prod"])))


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["fuzzy-pd", "fuzzy1", "sugeno-pd"]), st.data())
def test_every_rule_set_the_editor_can_make_round_trips_through_fis_and_json(preset, data):
    rs = load_preset(preset)
    for _ in range(data.draw(st.integers(1, 6), label="edits")):
        try:
            _random_edit(rs, data).apply(rs)
        except EditRefused:
            continue
        assert RuleSet.from_json(rs.to_json()).to_dict() == rs.to_dict()
        again = parse_fis(format_fis(rs))
        assert again.to_dict() == {**rs.to_dict(), "description": again.description}


def test_a_lookup_table_over_many_inputs_is_refused_not_built():
    from stewart_gui.core.fuzzy import compile_ruleset

    ev = compile_ruleset(_many_inputs(9))
    with pytest.raises(ValueError, match="lookup table .* 9 inputs"):
        ev.lookup_table()
