"""Fuzzy engine: scikit-fuzzy's ``compute()`` beside our compiled engine (Mamdani), and an
explicit numpy evaluation beside it for Sugeno (scikit-fuzzy has no Sugeno systems); same
inputs, one run."""

from __future__ import annotations

import itertools
import statistics
import warnings

import numpy as np

from stewart_gui.benchmarks import BenchRow, median_time_us


def _points(ruleset, n: int, seed: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [{v.name: float(rng.uniform(*v.range)) for v in ruleset.inputs} for _ in range(n)]


def _interleaved(cases: list[tuple], repeat: int) -> list[float]:
    """Median µs of each (func, inner) case, sampling them in turn so that all see the same
    load (the machine is shared)."""
    samples: list[list[float]] = [[] for _ in cases]
    for _ in range(repeat):
        for out, (func, inner) in zip(samples, cases):
            out.append(median_time_us(func, repeat=1, inner=inner))
    return [statistics.median(s) for s in samples]


def _case(preset: str, quick: bool) -> list[BenchRow]:
    from skfuzzy import control as ctrl

    from stewart_gui.core.fuzzy import compile_ruleset, load_preset, to_skfuzzy

    rs = load_preset(preset)
    ev = compile_ruleset(rs)
    sim = ctrl.ControlSystemSimulation(to_skfuzzy(rs))
    repeat, inner_ref, inner = (3, 2, 200) if quick else (21, 3, 1000)
    # distinct inputs for every call, so that skfuzzy's cache never answers
    ref_points = iter(_points(rs, repeat * inner_ref + 1, seed=1))

    def reference():
        sim.inputs(next(ref_points))
        sim.compute()

    cycle = itertools.cycle(_points(rs, 1000, seed=3))
    table = ev.lookup_table()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # skfuzzy 0.5 on numpy 2
        ref_us, ours_us, table_us = _interleaved(
            [
                (reference, inner_ref),
                (lambda: ev.evaluate(next(cycle)), inner),
                (lambda: table.evaluate(next(cycle)), inner),
            ],
            repeat,
        )
        # equivalence on the same kind of inputs, reported beside the speed
        check = _points(rs, 30 if quick else 300, seed=2)
        worst = 0.0
        for p in check:
            sim.inputs(p)
            sim.compute()
            ours = ev.evaluate(p)
            for o in rs.outputs:
                span = o.range[1] - o.range[0]
                worst = max(worst, abs(ours[o.name] - sim.output[o.name]) / span)
    name = rs.name
    return [
        BenchRow(
            "fuzzy",
            f"{name}: engine, one inference",
            ours_us,
            ref_us,
            "skfuzzy ControlSystemSimulation.compute()",
            ">= 500x faster, <= 20 us" if preset == "fuzzy-pd" else "",
            {"max |ours - skfuzzy| / output span": f"{worst:.2e} on {len(check)} inputs"},
        ),
        BenchRow(
            "fuzzy",
            f"{name}: lookup table, one inference",
            table_us,
            ref_us,
            "skfuzzy ControlSystemSimulation.compute()",
            "<= 3 us" if preset == "fuzzy-pd" else "",
            {
                "table": f"{table.points_per_axis} points per axis, max error "
                + ", ".join(f"{k} {v:.2e} of span" for k, v in table.max_error_fraction.items())
            },
        ),
    ]


class _NumpySugeno:
    """A zero-order Sugeno system evaluated with numpy, written out from the definition:
    trapezoidal memberships (triangles are trapezoids with b = c), AND by product of one term
    per input, activation-weighted average of the rules' constants. The reference for speed
    and agreement; it shares no code with the engine."""

    def __init__(self, ruleset) -> None:
        self.names = [v.name for v in ruleset.inputs]
        self.ranges = np.array([v.range for v in ruleset.inputs])
        self.feet = []
        for v in ruleset.inputs:
            p = np.array(
                [
                    t.params if len(t.params) == 4 else [*t.params[:2], *t.params[1:]]
                    for t in v.terms
                ],
                dtype=float,
            )
            self.feet.append(p)
        index = [{t.name: k for k, t in enumerate(v.terms)} for v in ruleset.inputs]
        self.rule_terms = np.array(
            [[index[i][c.term] for i, c in enumerate(r.antecedents)] for r in ruleset.rules]
        )
        out = ruleset.outputs[0]
        consts = {t.name: t.params[0] for t in out.terms}
        self.z = np.array([consts[r.consequents[0].term] for r in ruleset.rules])
        self.w = np.array([r.weight for r in ruleset.rules])
        self.default = sum(out.range) / 2.0

    def __call__(self, inputs: dict[str, float]) -> float:
        x = np.clip([inputs[n] for n in self.names], self.ranges[:, 0], self.ranges[:, 1])
        act = self.w.copy()
        for i, p in enumerate(self.feet):
            a, b, c, d = p.T
            with np.errstate(divide="ignore", invalid="ignore"):
                up = np.where(x[i] >= b, 1.0, np.where(x[i] > a, (x[i] - a) / (b - a), 0.0))
                down = np.where(x[i] <= c, 1.0, np.where(x[i] < d, (d - x[i]) / (d - c), 0.0))
            act *= np.minimum(up, down)[self.rule_terms[:, i]]
        total = act.sum()
        return float(act @ self.z / total) if total > 0 else self.default


def _sugeno_case(quick: bool) -> list[BenchRow]:
    from stewart_gui.core.fuzzy import compile_ruleset, load_preset

    rs = load_preset("sugeno-pd")
    ev = compile_ruleset(rs)
    ref = _NumpySugeno(rs)
    out = rs.outputs[0]
    repeat, inner_ref, inner = (3, 200, 200) if quick else (21, 1000, 1000)
    cycle = itertools.cycle(_points(rs, 1000, seed=3))
    table = ev.lookup_table()
    ours_us, ref_us, table_us = _interleaved(
        [
            (lambda: ev.evaluate(next(cycle)), inner),
            (lambda: ref(next(cycle)), inner_ref),
            (lambda: table.evaluate(next(cycle)), inner),
        ],
        repeat,
    )
    check = _points(rs, 30 if quick else 300, seed=2)
    span = out.range[1] - out.range[0]
    worst = max(abs(ev.evaluate(p)[out.name] - ref(p)) / span for p in check)
    name = f"{rs.name} (Sugeno, {len(rs.inputs)} inputs, {len(rs.rules)} rules)"
    return [
        BenchRow(
            "fuzzy",
            f"{name}: engine, one inference",
            ours_us,
            ref_us,
            "explicit numpy evaluation",
            "<= 10 us",
            {"max |ours - numpy| / output span": f"{worst:.2e} on {len(check)} inputs"},
        ),
        BenchRow(
            "fuzzy",
            f"{name}: lookup table, one inference",
            table_us,
            ref_us,
            "explicit numpy evaluation",
            "",
            {
                "table": f"{table.points_per_axis} points per axis, max error "
                + ", ".join(f"{k} {v:.2e} of span" for k, v in table.max_error_fraction.items())
            },
        ),
    ]


def run(quick: bool) -> list[BenchRow]:
    return _case("fuzzy-pd", quick) + _case("fuzzy1", quick) + _sugeno_case(quick)
