"""The rule-set model: JSON round trip, validation, edits that keep the set valid."""

from __future__ import annotations

import json

import pytest

from stewart_gui.core.fuzzy import (
    PRESET_NAMES,
    Clause,
    Consequent,
    EditRefused,
    Rule,
    RuleSet,
    RuleSetError,
    Term,
    load_preset,
)

PAPER = {  # the paper's inputs, ranges and term names (issue 3)
    "fuzzy1": (
        {"x": (-200, 200), "y": (-200, 200)},
        ["ENG", "ENP", "EC", "EPP", "EPG"],
        {"roll": (-6, 6), "pitch": (-6, 6)},
        ["NG", "NP", "Z", "PP", "PG"],
    ),
    "fuzzy2": (
        {"x": (-150, 150), "dx": (-600, 600)},
        ["ENG", "ENP", "Z", "EPP", "EPG"],
        {"roll": (-6, 6)},
        ["PNG", "PNM", "PNP", "PC", "PPP", "PPM", "PPG"],
    ),
    "fuzzy3": (
        {"x": (-150, 150), "dx": (-150, 150)},
        ["NG", "NP", "Z", "PP", "PG"],
        {"roll": (-4, 4)},
        ["NG", "NP", "PC", "PP", "PG"],
    ),
    "fuzzy-pd": (
        {"x": (-150, 150), "dx": (-600, 600)},
        ["ENG", "ENP", "Z", "EPP", "EPG"],
        {"roll": (-5, 5)},
        ["PNG", "PNM", "PNP", "PC", "PPP", "PPM", "PPG"],
    ),
}


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_use_the_papers_variables_ranges_and_terms(name):
    rs = load_preset(name)
    ins, in_terms, outs, out_terms = PAPER[name]
    assert {v.name: v.range for v in rs.inputs} == ins
    assert {v.name: v.range for v in rs.outputs} == outs
    assert all(v.term_names() == in_terms for v in rs.inputs)
    assert all(v.term_names() == out_terms for v in rs.outputs)
    assert "reconstruct" in rs.description
    assert rs.validate() == []  # valid and no coverage gap


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_json_round_trip_is_exact(name):
    rs = load_preset(name)
    again = RuleSet.from_json(rs.to_json())
    assert again.to_dict() == rs.to_dict()
    assert json.loads(rs.to_json())["schema_version"] == 1


@pytest.mark.parametrize(
    "mangle, expected",
    [
        (lambda d: d.pop("inputs"), "missing 'inputs'"),
        (lambda d: d.update(schema_version=99), "schema_version"),
        (lambda d: d["inputs"][1]["terms"][2].pop("params"), "inputs[1].terms[2]"),
        (lambda d: d["rules"][3]["if"][0].update(term=7), "rules[3].if[0]"),
        (lambda d: d["outputs"][0].update(range=[1]), "outputs[0].range"),
        (lambda d: d["settings"].update(colour="red"), "colour"),
    ],
)
def test_bad_json_names_the_problem(mangle, expected):
    d = load_preset("fuzzy-pd").to_dict()
    mangle(d)
    with pytest.raises(RuleSetError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        RuleSet.from_json(json.dumps(d))


def test_not_json_at_all_gives_the_line():
    with pytest.raises(RuleSetError, match="line 2"):
        RuleSet.from_json('{\n  "name": oops\n}')


def test_validation_reports_each_kind_of_problem():
    rs = load_preset("fuzzy-pd")
    rs.inputs[0].terms[1].params = [0.0, -60.0, -120.0]  # out of order
    rs.inputs[1].terms[0].params = [700.0, 800.0, 900.0, 950.0]  # beyond the range
    rs.rules[0].antecedents[0].term = "HUGE"  # unknown term
    messages = [i.message for i in rs.validate() if i.severity == "error"]
    assert any("x.ENP" in m and "out of order" in m for m in messages)
    assert any("dx.ENG" in m and "outside the range" in m for m in messages)
    assert any("rule 1" in m and "'HUGE'" in m for m in messages)


def test_coverage_gap_is_found_where_no_rule_fires():
    rs = load_preset("fuzzy3")
    # drop every rule that names x = PG: no rule fires once x is beyond where PP ends (120 mm)
    for i in reversed(range(len(rs.rules))):
        if rs.rules[i].antecedents[0].term == "PG":
            rs.remove_rule(i)
    gaps = [i for i in rs.validate() if i.code == "coverage-gap"]
    assert len(gaps) == 1
    (gap,) = rs.coverage_gaps()
    assert gap.box["x"][0] == pytest.approx(120, abs=6) and gap.box["x"][1] == 150
    assert gap.box["dx"] == (-150, 150)


def test_edits_apply_or_refuse_with_a_reason_and_leave_the_set_unchanged():
    rs = load_preset("fuzzy-pd")
    seen = []
    rs.changed.connect(seen.append)
    rs.move_vertex("x", "Z", 1, 5.0)
    assert rs.variable("x").term("Z").params == [-60.0, 5.0, 60.0]
    before = rs.to_dict()
    with pytest.raises(EditRefused, match="out of order"):
        rs.move_vertex("x", "Z", 1, 80.0)  # past the right foot
    with pytest.raises(EditRefused, match="used by rule"):
        rs.remove_term("x", "Z")
    with pytest.raises(EditRefused, match="unknown term"):
        rs.add_rule(Rule([Clause("x", "nope")], [Consequent("roll", "PC")]))
    with pytest.raises(EditRefused, match="already has"):
        rs.add_term("x", Term("Z", "triangle", [0, 1, 2]))
    assert rs.to_dict() == before
    rs.add_term("x", Term("W", "gaussian", [10.0, 0.0]))
    rs.rename_term("x", "Z", "ZE")
    assert all(c.term != "Z" for r in rs.rules for c in r.antecedents if c.variable == "x")
    rs.remove_term("x", "W")
    assert seen == ["move x.Z", "add term x.W", "rename x.Z", "remove term x.W"]


def test_gains_and_settings_are_edited_through_checks():
    rs = load_preset("fuzzy-pd")
    rs.set_gain("dx", 2.0)
    assert rs.binding.inputs["dx"].gain == 2.0
    with pytest.raises(EditRefused, match="positive"):
        rs.set_gain("dx", -1.0)
    with pytest.raises(EditRefused, match="no binding"):
        rs.set_gain("speed", 1.0)
    with pytest.raises(EditRefused, match="scikit-fuzzy semantics supports only"):
        rs.set_setting("implication", "prod")
    rs.set_setting("semantics", "matlab")
    rs.set_setting("implication", "prod")
    with pytest.raises(EditRefused, match="output_samples"):
        rs.set_setting("output_samples", 1)
    assert rs.settings.output_samples == 201
