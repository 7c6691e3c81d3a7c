"""Build the scikit-fuzzy ``ControlSystem`` for a rule set (the engine's reference).

The only module of the fuzzy package that imports scikit-fuzzy (and, through it, scipy and
networkx), so the GUI starts without them. Shapes use skfuzzy's own generators; input
universes hold every kink of the piecewise shapes, so skfuzzy's interpolated fuzzification
is exact for them and within ~1e-6 for the smooth ones.
"""

from __future__ import annotations

import numpy as np

from stewart_gui.core.fuzzy.model import RuleSet
from stewart_gui.core.fuzzy.shapes import breakpoints


def _probor(a, b):
    return a + b - a * b


_AND = {"min": np.fmin, "prod": np.multiply}
_OR = {"max": np.fmax, "probor": _probor}


def _skfuzzy_mf(shape: str, p: list[float], x: np.ndarray) -> np.ndarray:
    import skfuzzy as fuzz

    if shape == "triangle":
        return fuzz.trimf(x, p)
    if shape == "trapezoid":
        return fuzz.trapmf(x, p)
    if shape == "gaussian":  # ours (MATLAB): sigma, center; skfuzzy: mean, sigma
        return fuzz.gaussmf(x, p[1], p[0])
    if shape == "gaussian2":
        return fuzz.gauss2mf(x, p[1], p[0], p[3], p[2])
    if shape == "bell":
        return fuzz.gbellmf(x, *p)
    if shape == "sigmoid":  # ours (MATLAB): slope, center; skfuzzy: center, slope
        return fuzz.sigmf(x, p[1], p[0])
    if shape == "s":
        return fuzz.smf(x, *p)
    if shape == "z":
        return fuzz.zmf(x, *p)
    if shape == "pi":
        return fuzz.pimf(x, *p)
    if shape == "dsigmoid":  # skfuzzy's dsigmf is the plain difference; MATLAB's its magnitude
        return np.abs(fuzz.sigmf(x, p[1], p[0]) - fuzz.sigmf(x, p[3], p[2]))
    if shape == "psigmoid":
        return fuzz.psigmf(x, p[1], p[0], p[3], p[2])
    if shape in ("lins", "linz"):  # no skfuzzy generator: the same samples, computed here
        from stewart_gui.core.fuzzy.shapes import evaluate_mf

        return evaluate_mf(shape, p, x)
    raise ValueError(f"scikit-fuzzy has no generator for the {shape!r} shape")


def to_skfuzzy(ruleset: RuleSet, input_points: int = 2001):
    """The ``skfuzzy.control.ControlSystem`` computing the same rule set.

    Refuses (ValueError) what scikit-fuzzy cannot express: Sugeno systems, product
    implication, aggregations other than max, and the shapes it has no generator for.
    """
    from skfuzzy import control as ctrl

    errors = ruleset.errors()
    if errors:
        raise ValueError(f"rule set {ruleset.name!r} is not valid: {errors[0].message}")
    s = ruleset.settings
    if ruleset.is_sugeno:
        raise ValueError(
            "scikit-fuzzy's control API has no Sugeno (Takagi-Sugeno-Kang) systems: its "
            "consequents are fuzzy sets, not output functions; evaluate this rule set with "
            "compile_ruleset"
        )
    if any(c.negated for r in ruleset.rules for c in r.consequents):
        raise ValueError("scikit-fuzzy cannot negate a consequent (MATLAB's negative index)")
    if s.implication != "min" or s.aggregation != "max":
        raise ValueError("scikit-fuzzy supports only implication 'min' and aggregation 'max'")
    variables = {}
    for v in ruleset.inputs:
        lo, hi = v.range
        kinks = [b for t in v.terms for b in breakpoints(t.shape, t.params) if lo < b < hi]
        ant = ctrl.Antecedent(np.union1d(np.linspace(lo, hi, input_points), kinks), v.name)
        for t in v.terms:
            ant[t.name] = _skfuzzy_mf(t.shape, t.params, ant.universe)
        variables[v.name] = ant
    for v in ruleset.outputs:
        con = ctrl.Consequent(
            np.linspace(v.range[0], v.range[1], s.output_samples),
            v.name,
            defuzzify_method=s.defuzzification,
        )
        for t in v.terms:
            con[t.name] = _skfuzzy_mf(t.shape, t.params, con.universe)
        variables[v.name] = con
    rules = []
    for i, r in enumerate(ruleset.rules, start=1):
        expr = None
        for c in r.antecedents:
            term = variables[c.variable][c.term]
            term = ~term if c.negated else term
            expr = term if expr is None else (expr & term if r.connective == "and" else expr | term)
        consequents = [variables[c.variable][c.term] % r.weight for c in r.consequents]
        rules.append(
            ctrl.Rule(
                expr, consequents, label=f"rule {i}", and_func=_AND[s.and_op], or_func=_OR[s.or_op]
            )
        )
    return ctrl.ControlSystem(rules)


def skfuzzy_evaluate(system, inputs: dict[str, float]) -> dict[str, float]:
    """One ``compute()`` on a fresh simulation (outputs skfuzzy could not give are absent)."""
    from skfuzzy import control as ctrl

    sim = ctrl.ControlSystemSimulation(system)
    used = {a.label for a in system.antecedents}  # skfuzzy refuses inputs no rule reads
    sim.inputs({k: v for k, v in inputs.items() if k in used})
    sim.compute()
    return dict(sim.output)
