"""MATLAB and Octave .fis files read as MATLAB reads them, and Sugeno systems, checked against
the independent evaluator in reference.py (not the engine) and, for tipper, MATLAB's own
published evalfis values."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from stewart_gui.core.fuzzy import RuleSet, compile_ruleset
from stewart_gui.core.fuzzy.fis import FisError, FisWarning, format_fis, parse_fis, read_fis
from tests.core.fuzzy import reference

DATA = Path(__file__).parent / "data"
QUIRKS = sorted((DATA / "quirks").glob("*.fis"))
SUGENO = sorted((DATA / "sugeno").glob("*.fis"))
ALL = [DATA / "tipper.fis", *QUIRKS, *SUGENO]


def _read(path: Path) -> RuleSet:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FisWarning)
        return read_fis(path)


def _points(rs: RuleSet, n: int, seed: int) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    pts = [[float(rng.uniform(*v.range)) for v in rs.inputs] for _ in range(n)]
    pts += [[v.range[0] for v in rs.inputs], [v.range[1] for v in rs.inputs]]
    return pts


def _worst(text: str, rs: RuleSet, n: int = 200) -> float:
    """Largest |engine - reference| over output span, over random points and the corners."""
    fis = reference.read(text)
    ev = compile_ruleset(rs)
    worst = 0.0
    for p in _points(rs, n, seed=7):
        ours = ev.evaluate(dict(zip(ev.input_names, p)))
        for v, want in zip(rs.outputs, reference.evaluate(fis, p)):
            worst = max(worst, abs(ours[v.name] - want) / (v.range[1] - v.range[0]))
    return worst


@pytest.mark.parametrize("path", SUGENO, ids=lambda p: p.name)
@pytest.mark.parametrize("defuzz", ["wtaver", "wtsum"])
def test_sugeno_agrees_with_the_independent_evaluator_to_1e_9_of_span(path, defuzz):
    text = path.read_text().replace("DefuzzMethod='wtaver'", f"DefuzzMethod='{defuzz}'")
    rs = parse_fis(text)
    assert rs.is_sugeno and rs.settings.defuzzification == defuzz
    assert _worst(text, rs) <= 1e-9


@pytest.mark.parametrize("path", SUGENO, ids=lambda p: p.name)
@pytest.mark.parametrize(
    "and_or", [("min", "max"), ("prod", "probor"), ("min", "probor"), ("prod", "max")]
)
def test_sugeno_and_or_methods(path, and_or):
    text = path.read_text()
    for key, value in zip(("AndMethod", "OrMethod"), and_or):
        text = "\n".join(
            f"{key}='{value}'" if line.startswith(key) else line for line in text.splitlines()
        )
    assert _worst(text, parse_fis(text)) <= 1e-9


def test_zero_order_sugeno_by_hand():
    # x = 50: N 0, Z 0.5, P 0.5; dx = 0: neg = pos = exp(-50^2 / (2 * 20^2))
    rs = read_fis(DATA / "sugeno" / "zero_order.fis")
    g = np.exp(-(50.0**2) / 800.0)
    w = [0.0, 0.0, 0.5 * 0.5, (1 - 0.5) * g, 0.5 + g - 0.5 * g]  # prod, weights, probor
    z = [8, 3, -3, -8, -3]
    expected = sum(a * b for a, b in zip(w, z)) / sum(w)
    out = compile_ruleset(rs).evaluate({"x": 50.0, "dx": 0.0})["tilt"]
    assert out == pytest.approx(expected, abs=1e-12)


def test_first_order_sugeno_by_hand():
    # x = 0: low = high = 0.5; dx = 0: slow = 1, fast = 0
    rs = read_fis(DATA / "sugeno" / "first_order.fis")
    out = compile_ruleset(rs).evaluate({"x": 0.0, "dx": 0.0})
    # roll: rule 1 (0.5, a = 0.5) and rule 3 (OR: max(0.5, 1) = 1, b = 1): (0.25 + 1) / 1.5
    assert out["roll"] == pytest.approx((0.5 * 0.5 + 1.0 * 1.0) / 1.5, abs=1e-12)
    # pitch: rule 1 (0.5, c = 1), rule 3 (1, d = -1): (0.5 - 1) / 1.5
    assert out["pitch"] == pytest.approx((0.5 * 1.0 + 1.0 * -1.0) / 1.5, abs=1e-12)


@pytest.mark.parametrize("path", [DATA / "tipper.fis", *QUIRKS], ids=lambda p: p.name)
@pytest.mark.parametrize("defuzz", ["centroid", "bisector", "mom", "som", "lom"])
def test_mamdani_agrees_with_the_independent_evaluator_to_1e_3_of_span(path, defuzz):
    text = "\n".join(
        f"DefuzzMethod='{defuzz}'" if line.strip().startswith("DefuzzMethod") else line
        for line in path.read_text().splitlines()
    )
    assert _worst(text, _read_text(text)) <= 1e-3


@pytest.mark.parametrize(
    "imp_agg", [("min", "max"), ("prod", "max"), ("min", "sum"), ("prod", "probor")]
)
@pytest.mark.parametrize("and_or", [("min", "max"), ("prod", "probor")])
def test_mamdani_methods_agree_with_the_independent_evaluator(imp_agg, and_or):
    text = (DATA / "quirks" / "padded_params.fis").read_text()
    for key, value in zip(("ImpMethod", "AggMethod", "AndMethod", "OrMethod"), imp_agg + and_or):
        text = text.replace(
            f"{key}='{'min' if key in ('ImpMethod', 'AndMethod') else 'max'}'", f"{key}='{value}'"
        )
    rs = _read_text(text)
    assert (rs.settings.implication, rs.settings.aggregation) == imp_agg
    assert _worst(text, rs) <= 1e-3


def _read_text(text: str) -> RuleSet:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FisWarning)
        return parse_fis(text)


def test_padded_parameter_vectors_are_read_as_matlab_uses_them():
    rs = read_fis(DATA / "quirks" / "padded_params.fis")
    assert rs.variable("temp").term("good").params == [-10.0, 0.0, 10.0]
    assert rs.variable("flow").term("soft").params == [0.3, -1.0]


def test_non_zero_padding_is_ignored_with_a_warning():
    text = (
        (DATA / "quirks" / "padded_params.fis").read_text().replace("[-10 0 10 0]", "[-10 0 10 4]")
    )
    with pytest.warns(FisWarning, match="line 22: .*ignored"):
        rs = parse_fis(text)
    assert rs.variable("temp").term("good").params == [-10.0, 0.0, 10.0]


def test_empty_methods_mean_matlabs_defaults():
    rs = read_fis(DATA / "quirks" / "octave_empty_methods.fis")
    s = rs.settings
    assert (s.and_op, s.or_op, s.implication, s.aggregation, s.defuzzification) == (
        "min",
        "max",
        "min",
        "max",
        "centroid",
    )


def test_empty_methods_of_a_sugeno_system_mean_sugfis_defaults():
    text = (DATA / "sugeno" / "zero_order.fis").read_text()
    for key in ("AndMethod", "OrMethod", "ImpMethod", "AggMethod", "DefuzzMethod"):
        text = "\n".join(f"{key}=''" if ln.startswith(key) else ln for ln in text.splitlines())
    s = parse_fis(text).settings
    assert (s.and_op, s.or_op, s.defuzzification) == ("prod", "probor", "wtaver")


def test_repeated_mf_index_is_read_in_order_with_a_warning():
    with pytest.warns(FisWarning, match=r"\[Input1\].*\[1, 2, 2\].*in the order"):
        rs = read_fis(DATA / "quirks" / "repeated_mf_index.fis")
    assert rs.variable("angle").term_names() == ["left", "centre", "right"]
    # angle 1 is 'right' (the second MF2) -> rule 3 -> push_left, whose mom is -10
    assert compile_ruleset(rs).evaluate({"angle": 1.0})["force"] == pytest.approx(-10.0)


def test_spaces_and_comments_are_read():
    rs = read_fis(DATA / "quirks" / "spaces_and_comments.fis")
    assert [v.name for v in rs.inputs] == ["error", "rate"]
    assert rs.variable("u").term("up").shape == "dsigmoid"
    assert rs.rules[2].weight == 0.8 and rs.rules[2].connective == "or"


@pytest.mark.parametrize(
    "edit, expected",
    [
        ("AndMethod='einstein_product'", "line 10: AndMethod 'einstein_product' is not one of"),
        (
            "DefuzzMethod='centroid'",
            "line 14: DefuzzMethod 'centroid' is not one of MATLAB's methods for a sugeno",
        ),
    ],
)
def test_what_matlab_lacks_is_refused_naming_the_line(edit, expected):
    lines = (DATA / "sugeno" / "first_order.fis").read_text().splitlines()
    key = edit.split("=")[0]
    text = "\n".join(edit if ln.startswith(key) else ln for ln in lines)
    with pytest.raises(FisError, match=expected):
        parse_fis(text)


def test_a_mamdani_output_with_a_sugeno_function_is_refused_naming_the_line():
    text = (DATA / "tipper.fis").read_text().replace("'trimf',[0 5 10]", "'constant',[5]")
    with pytest.raises(FisError, match="line 33: membership function 'constant' is not one"):
        parse_fis(text)


def test_a_linear_output_with_too_few_coefficients_is_refused_naming_the_line():
    text = (DATA / "sugeno" / "first_order.fis").read_text().replace("[2 -1 0.5]", "[2 -1]")
    with pytest.raises(FisError, match="line 34: MF1 'a' takes 3 parameters, got 2"):
        parse_fis(text)


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_every_test_file_round_trips_through_fis_and_json_exactly(path, tmp_path):
    rs = _read(path)
    text = format_fis(rs)
    again = parse_fis(text)
    assert again.to_dict() == {**rs.to_dict(), "description": again.description}
    assert format_fis(again) == text
    assert RuleSet.from_json(rs.to_json()).to_dict() == rs.to_dict()
    a, b = compile_ruleset(rs), compile_ruleset(again)
    for p in _points(rs, 30, seed=1):
        point = dict(zip(a.input_names, p))
        assert a.evaluate(point) == b.evaluate(point)


@pytest.mark.parametrize("path", SUGENO, ids=lambda p: p.name)
def test_sugeno_lookup_table_stays_close_to_the_engine(path):
    ev = compile_ruleset(read_fis(path))
    table = ev.lookup_table()
    assert all(f < 0.02 for f in table.max_error_fraction.values())


def test_sugeno_inference_shows_each_rule_for_the_rule_viewer():
    rs = read_fis(DATA / "sugeno" / "zero_order.fis")
    inf = compile_ruleset(rs).infer({"x": 50.0, "dx": 0.0})
    z, w = inf.aggregated["tilt"]
    assert sorted(z.tolist()) == z.tolist() and len(z) == len(rs.rules)
    assert float((z * w).sum() / w.sum()) == pytest.approx(inf.outputs["tilt"], abs=1e-12)
    assert inf.defaulted == ()


def test_sugeno_default_when_no_rule_fires():
    text = (DATA / "sugeno" / "first_order.fis").read_text()
    rs = parse_fis(text.replace("MF2='fast':'smf',[0 2]", "MF2='fast':'smf',[1.9 2]"))
    rs.rules = [rs.rules[1]]  # x low AND dx fast: nothing at dx = 0
    ev = compile_ruleset(rs)
    inf = ev.infer({"x": 0.0, "dx": 0.0})
    assert set(inf.defaulted) == {"roll", "pitch"} and inf.outputs["roll"] == 0.0


def test_skfuzzy_refuses_a_sugeno_system_clearly():
    from stewart_gui.core.fuzzy import to_skfuzzy

    with pytest.raises(ValueError, match="scikit-fuzzy.* no Sugeno"):
        to_skfuzzy(read_fis(DATA / "sugeno" / "zero_order.fis"))


@pytest.mark.parametrize("agg", ["max", "sum"])
def test_a_negated_consequent_is_the_complement_of_the_output_set(agg):
    # MATLAB reads a negative output index as NOT that output MF (1 - mf)
    text = (DATA / "quirks" / "padded_params.fis").read_text()
    text = text.replace("0 3, 1 (0.5) : 1", "0 3, -1 (0.5) : 1").replace(
        "AggMethod='max'", f"AggMethod='{agg}'"
    )
    rs = _read_text(text)
    assert rs.rules[3].consequents[0].negated
    assert "valve is not close" in rs.rules[3].describe()
    assert _worst(text, rs) <= 1e-3
    assert "0 3, -1 (0.5) : 1" in format_fis(rs)
    assert RuleSet.from_json(rs.to_json()).to_dict() == rs.to_dict()


def test_a_negated_sugeno_output_is_refused_naming_the_line():
    text = (DATA / "sugeno" / "zero_order.fis").read_text().replace("2 0, 2 (0.5)", "2 0, -2 (0.5)")
    with pytest.raises(FisError, match="line 43: a Sugeno output cannot be negated"):
        parse_fis(text)


@pytest.mark.parametrize("and_op", ["prod", "min"])
@pytest.mark.parametrize("defuzz", ["wtaver", "wtsum"])
def test_sugeno_pd_agrees_with_the_independent_evaluator(and_op, defuzz):
    from stewart_gui.core.fuzzy import load_preset

    rs = load_preset("sugeno-pd")
    rs.set_setting("and_op", and_op)
    rs.set_setting("defuzzification", defuzz)
    assert compile_ruleset(rs)._pair_table is not None  # the two-input fast path
    assert _worst(format_fis(rs), rs, n=400) <= 1e-9
