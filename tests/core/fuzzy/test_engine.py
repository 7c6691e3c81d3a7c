"""The compiled engine against scikit-fuzzy, and its promises: defaults, threads, tables."""

from __future__ import annotations

import random
import threading

import numpy as np
import pytest
from skfuzzy import control as ctrl

from stewart_gui.core.fuzzy import (
    PRESET_NAMES,
    Clause,
    Consequent,
    InferenceSettings,
    Rule,
    RuleSet,
    Term,
    Variable,
    compile_ruleset,
    load_preset,
    to_skfuzzy,
)
from stewart_gui.core.fuzzy.skfuzzy_bridge import skfuzzy_evaluate

# scikit-fuzzy 0.5 calls np.maximum with a positional out argument (deprecated in numpy 2)
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_match_skfuzzy_on_10000_random_inputs(name):
    rs = load_preset(name)
    ev = compile_ruleset(rs)
    rng = np.random.default_rng(hash(name) % 2**32)
    # a little beyond the ranges too: both clip to them
    inputs = {v.name: rng.uniform(v.range[0] * 1.1, v.range[1] * 1.1, 10_000) for v in rs.inputs}
    sim = ctrl.ControlSystemSimulation(to_skfuzzy(rs))
    sim.inputs(inputs)
    sim.compute()
    ours = ev.evaluate_many(inputs)
    for out in rs.outputs:
        span = out.range[1] - out.range[0]
        assert np.max(np.abs(ours[out.name] - sim.output[out.name])) <= 1e-3 * span


def _random_term(rnd: random.Random, name: str, lo: float, hi: float) -> Term:
    span = hi - lo
    pts = sorted(rnd.uniform(lo - 0.1 * span, hi + 0.1 * span) for _ in range(4))
    c = rnd.uniform(lo, hi)
    w = rnd.uniform(0.05, 0.4) * span
    shape = rnd.choice(
        ["triangle", "trapezoid", "gaussian", "gaussian2", "bell", "sigmoid", "s", "z", "pi"]
    )
    params = {
        "triangle": [pts[0], c if pts[0] <= c <= pts[3] else (pts[0] + pts[3]) / 2, pts[3]],
        "trapezoid": pts,
        "gaussian": [w / 2, c],
        "gaussian2": [w / 3, min(c, c + w / 4), w / 2, c + w / 4],
        "bell": [w / 2, rnd.uniform(1, 4), c],
        "sigmoid": [rnd.choice([-1, 1]) * 8 / w, c],
        "s": [c - w / 2, c + w / 2],
        "z": [c - w / 2, c + w / 2],
        "pi": [pts[0], pts[1], pts[2] + 1e-3 * span, pts[3] + 2e-3 * span],
    }[shape]
    return Term(name, shape, params)


def _random_ruleset(seed: int) -> RuleSet:
    rnd = random.Random(seed)

    def var(name, lo, hi):
        terms = [_random_term(rnd, f"t{k}", lo, hi) for k in range(rnd.randint(2, 5))]
        return Variable(name, (lo, hi), terms)

    inputs = [
        var(f"in{i}", rnd.uniform(-50, 0), rnd.uniform(1, 50)) for i in range(rnd.randint(1, 3))
    ]
    outputs = [
        var(f"out{i}", rnd.uniform(-10, 0), rnd.uniform(1, 10)) for i in range(rnd.randint(1, 2))
    ]
    rules = []
    for _ in range(rnd.randint(3, 12)):
        clauses = [
            Clause(v.name, rnd.choice(v.term_names()), rnd.random() < 0.2)
            for v in rnd.sample(inputs, rnd.randint(1, len(inputs)))
        ]
        cons = [
            Consequent(o.name, rnd.choice(o.term_names()))
            for o in rnd.sample(outputs, rnd.randint(1, len(outputs)))
        ]
        rules.append(
            Rule(clauses, cons, rnd.choice(["and", "or"]), rnd.choice([1.0, 1.0, 0.5, 0.8]))
        )
    settings = InferenceSettings(
        and_op=rnd.choice(["min", "prod"]),
        or_op=rnd.choice(["max", "probor"]),
        output_samples=rnd.choice([51, 101, 201, 333]),
    )
    return RuleSet(f"random {seed}", inputs, outputs, rules, settings)


@pytest.mark.parametrize("seed", range(30))
def test_random_rule_sets_match_skfuzzy(seed):
    rs = _random_ruleset(seed)
    assert not rs.errors(), rs.errors()
    ev = compile_ruleset(rs)
    system = to_skfuzzy(rs)
    rnd = random.Random(1000 + seed)
    for _ in range(25):
        point = {v.name: rnd.uniform(*v.range) for v in rs.inputs}
        ref = skfuzzy_evaluate(system, point)
        fast = ev.evaluate(point)
        detail = ev.infer(point)
        for out in rs.outputs:
            span = out.range[1] - out.range[0]
            if out.name in ref:
                assert abs(fast[out.name] - ref[out.name]) <= 1e-3 * span
                # the detailed path rebuilds skfuzzy's refined universe: closer still (what
                # is left is skfuzzy's interpolated fuzzification of the smooth shapes)
                assert abs(detail.outputs[out.name] - ref[out.name]) <= 1e-4 * span
            else:  # skfuzzy gives nothing when no rule fires: we give the default, and say so
                assert fast[out.name] == out.default_value
                assert out.name in detail.defaulted


def test_no_rule_firing_returns_the_default_and_says_so():
    x = Variable(
        "x", (0.0, 10.0), [Term("low", "triangle", [0, 1, 2]), Term("high", "triangle", [8, 9, 10])]
    )
    out = Variable(
        "u",
        (-1.0, 1.0),
        [Term("neg", "triangle", [-1, -0.5, 0]), Term("pos", "triangle", [0, 0.5, 1])],
        default=0.25,
    )
    rs = RuleSet(
        "gap",
        [x],
        [out],
        [
            Rule([Clause("x", "low")], [Consequent("u", "neg")]),
            Rule([Clause("x", "high")], [Consequent("u", "pos")]),
        ],
    )
    ev = compile_ruleset(rs)
    assert ev.evaluate({"x": 5.0}) == {"u": 0.25}
    result = ev.infer({"x": 5.0})
    assert result.defaulted == ("u",) and result.outputs == {"u": 0.25}
    assert result.firing.tolist() == [0.0, 0.0]
    assert ev.infer({"x": 1.0}).defaulted == ()
    # the same rule set in skfuzzy: no output at all
    assert skfuzzy_evaluate(to_skfuzzy(rs), {"x": 5.0}) == {}


def test_a_single_clipped_triangle_has_its_centroid_where_geometry_puts_it():
    # one rule firing at 0.5 on a triangle (0, 1, 2): the clipped shape is a symmetric
    # trapezoid, centroid 1; a right triangle (0, 0, 3) fully fired has centroid 1. (With
    # every vertex on an output sample, sampling loses nothing.)
    x = Variable("x", (0.0, 1.0), [Term("a", "triangle", [0, 0.5, 1])])
    u = Variable(
        "u", (0.0, 3.0), [Term("t", "triangle", [0, 1, 2]), Term("r", "triangle", [0, 0, 3])]
    )
    rs = RuleSet(
        "g",
        [x],
        [u],
        [Rule([Clause("x", "a")], [Consequent("u", "t")])],
        InferenceSettings(output_samples=31),
    )
    assert compile_ruleset(rs).evaluate({"x": 0.25})["u"] == pytest.approx(1.0, abs=1e-12)
    rs.replace_rule(0, Rule([Clause("x", "a")], [Consequent("u", "r")]))
    assert compile_ruleset(rs).evaluate({"x": 0.5})["u"] == pytest.approx(1.0, abs=1e-12)


def test_inference_exposes_firing_strengths_and_the_aggregated_set():
    rs = load_preset("fuzzy-pd")
    result = compile_ruleset(rs).infer({"x": 30.0, "dx": 0.0})
    # x = 30 is half Z, half EPP; dx = 0 is fully Z: two rules fire at 0.5
    assert result.memberships["x"]["Z"] == pytest.approx(0.5)
    assert result.memberships["x"]["EPP"] == pytest.approx(0.5)
    assert sorted(result.firing.tolist())[-2:] == pytest.approx([0.5, 0.5])
    assert sum(f > 0 for f in result.firing) == 2
    x, mu = result.aggregated["roll"]
    assert x[0] == -5 and x[-1] == 5 and mu.max() == pytest.approx(0.5)
    assert result.cuts["roll"]["PC"] == pytest.approx(0.5)
    assert result.cuts["roll"]["PPP"] == pytest.approx(0.5)


def test_two_threads_on_two_rule_sets_each_get_their_own_answers():
    a, b = compile_ruleset(load_preset("fuzzy-pd")), compile_ruleset(load_preset("fuzzy3"))
    points = [
        {"x": float(x), "dx": float(d)}
        for x, d in zip(np.linspace(-150, 150, 300), np.linspace(100, -100, 300))
    ]
    expected = {"a": [a.evaluate(p) for p in points], "b": [b.evaluate(p) for p in points]}
    got, barrier = {}, threading.Barrier(2)

    def work(key, ev):
        barrier.wait()
        got[key] = [ev.evaluate(p) for p in points for _ in range(3)][::3]

    threads = [
        threading.Thread(target=work, args=("a", a)),
        threading.Thread(target=work, args=("b", b)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == expected


def test_skfuzzy_simulations_on_one_system_do_disturb_each_other():
    # why the engine exists: the reference shares input state between simulations
    system = to_skfuzzy(load_preset("fuzzy-pd"))
    one, two = ctrl.ControlSystemSimulation(system), ctrl.ControlSystemSimulation(system)
    one.input["x"], one.input["dx"] = 100.0, 0.0
    two.input["x"], two.input["dx"] = -100.0, 0.0
    one.compute()
    assert one.output["roll"] < 0  # it computed with two's x


def test_inputs_are_clipped_and_bad_inputs_refused():
    ev = compile_ruleset(load_preset("fuzzy-pd"))
    assert ev.evaluate({"x": 1e6, "dx": 0}) == ev.evaluate({"x": 150, "dx": 0})
    with pytest.raises(ValueError, match="missing input 'dx'"):
        ev.evaluate({"x": 1.0})
    with pytest.raises(ValueError, match="not a finite number"):
        ev.evaluate({"x": float("nan"), "dx": 0})


def test_lookup_table_reports_its_error_and_keeps_to_it():
    ev = compile_ruleset(load_preset("fuzzy-pd"))
    table = ev.lookup_table()
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(300):
        p = {"x": rng.uniform(-150, 150), "dx": rng.uniform(-600, 600)}
        worst = max(worst, abs(table.evaluate(p)["roll"] - ev.evaluate(p)["roll"]))
    assert worst <= table.max_error["roll"] * 1.5
    assert table.max_error_fraction["roll"] < 0.01
    # exact at the grid nodes
    assert table.evaluate({"x": -150, "dx": 600})["roll"] == pytest.approx(
        ev.evaluate({"x": -150, "dx": 600})["roll"], abs=1e-12
    )


@pytest.mark.parametrize(
    "method, tolerance_deg",
    [
        ("bisector", 1e-9),
        # the maximum-based ones pick points where the set equals its maximum exactly, so a
        # last-bit difference (skfuzzy fuzzifies by interpolation) can add or drop a point of
        # the plateau: they agree to within one output sample (0.05 deg)
        ("mom", 0.05),
        ("som", 0.05),
        ("lom", 0.05),
    ],
)
def test_other_defuzzifications_match_skfuzzy(method, tolerance_deg):
    rs = load_preset("fuzzy-pd")
    rs.set_setting("defuzzification", method)
    ev, sim = compile_ruleset(rs), ctrl.ControlSystemSimulation(to_skfuzzy(rs))
    rng = np.random.default_rng(11)
    for _ in range(40):
        p = {"x": rng.uniform(-150, 150), "dx": rng.uniform(-600, 600)}
        sim.inputs(p)
        sim.compute()
        assert ev.evaluate(p)["roll"] == pytest.approx(sim.output["roll"], abs=tolerance_deg)


def _one_input_two_rules(**settings):
    # x = 0.25 on two triangles: "lo" 0.75, "hi" 0.25; lo -> u is A (peak 2), hi -> u is B (peak 6)
    x = Variable(
        "x", (0.0, 1.0), [Term("lo", "triangle", [-1, 0, 1]), Term("hi", "triangle", [0, 1, 2])]
    )
    u = Variable(
        "u", (0.0, 8.0), [Term("A", "triangle", [0, 2, 4]), Term("B", "triangle", [4, 6, 8])]
    )
    rules = [
        Rule([Clause("x", "lo")], [Consequent("u", "A")]),
        Rule([Clause("x", "hi")], [Consequent("u", "B")], weight=0.8),
    ]
    return compile_ruleset(
        RuleSet("m", [x], [u], rules, InferenceSettings(semantics="matlab", **settings))
    )


def _grid_mu(imp, agg):
    tri = lambda a, b, c: lambda v: max(0.0, min((v - a) / (b - a), (c - v) / (c - b)))  # noqa: E731
    A, B = tri(0, 2, 4), tri(4, 6, 8)
    wa, wb = 0.75, 0.25 * 0.8
    xs = [8 * j / 100 for j in range(101)]
    ia = [min(wa, A(v)) if imp == "min" else wa * A(v) for v in xs]
    ib = [min(wb, B(v)) if imp == "min" else wb * B(v) for v in xs]
    mu = [
        max(a, b) if agg == "max" else a + b if agg == "sum" else a + b - a * b
        for a, b in zip(ia, ib)
    ]
    return xs, mu


@pytest.mark.parametrize("imp", ["min", "prod"])
@pytest.mark.parametrize("agg", ["max", "sum", "probor"])
def test_matlab_operators_by_hand(imp, agg):
    xs, mu = _grid_mu(imp, agg)
    expected = sum(x * m for x, m in zip(xs, mu)) / sum(mu)
    got = _one_input_two_rules(implication=imp, aggregation=agg).evaluate({"x": 0.25})["u"]
    assert got == pytest.approx(expected, abs=1e-12)


def test_matlab_maximum_based_defuzzifications_by_hand():
    # min implication clips A at 0.75: its plateau spans 1.5..2.5 (samples 1.52..2.48)
    xs, mu = _grid_mu("min", "max")
    top = [x for x, m in zip(xs, mu) if m == max(mu)]
    assert _one_input_two_rules(defuzzification="mom").evaluate({"x": 0.25})["u"] == pytest.approx(
        sum(top) / len(top)
    )
    assert _one_input_two_rules(defuzzification="som").evaluate({"x": 0.25})["u"] == pytest.approx(
        min(top)
    )
    assert _one_input_two_rules(defuzzification="lom").evaluate({"x": 0.25})["u"] == pytest.approx(
        max(top)
    )
    half = sum(mu) / 2
    acc, bis = 0.0, None
    for x, m in zip(xs, mu):
        acc += m
        if acc >= half:
            bis = x
            break
    assert _one_input_two_rules(defuzzification="bisector").evaluate({"x": 0.25})[
        "u"
    ] == pytest.approx(bis)
