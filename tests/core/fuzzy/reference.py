"""An independent .fis evaluator for the tests: MATLAB's evalfis, written from its documentation.

It shares no code with stewart_gui (its own reader, its own membership functions, plain Python
loops, no numpy) so that agreement with the engine means something. Deliberately small: it
reads well-formed files only (the quirks it must know: padded parameter vectors, empty methods,
MF lines in file order, comments) and evaluates as MATLAB documents:

- Mamdani: fuzzify, AND/OR by min/max or prod/probor, times the rule weight, implication (min
  or prod) on the output MF sampled at 101 points of the range, aggregation (max, sum or
  probor), defuzzification (centroid, bisector, mom, som, lom) of the samples.
- Sugeno: the same activations weight each rule's output function (constant, or linear in the
  inputs); ``wtaver`` divides by their sum, ``wtsum`` does not.

When no rule fires, an output is the middle of its range (evalfis' documented default).
Inputs are clipped to their ranges first, as stewart_gui does (MATLAB warns instead).
"""

from __future__ import annotations

import math

SAMPLES = 101


def _num_list(text: str) -> list[float]:
    return [float(v) for v in text.strip().strip("[]").replace(",", " ").split()]


def read(text: str) -> dict:
    """The .fis text as {system: {...}, inputs: [...], outputs: [...], rules: [...]}."""
    fis: dict = {"system": {}, "inputs": [], "outputs": [], "rules": []}
    target = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line[0] in "%#":
            continue
        if line.startswith("["):
            head = line.strip("[] ")
            if head == "System":
                target = fis["system"]
            elif head.startswith("Input"):
                target = {"mfs": []}
                fis["inputs"].append(target)
            elif head.startswith("Output"):
                target = {"mfs": []}
                fis["outputs"].append(target)
            else:
                target = None  # [Rules]
            continue
        if target is None:
            left, right = line.split(",", 1)
            right, conn = right.rsplit(":", 1)
            cons, weight = right.split("(")
            fis["rules"].append(
                (
                    [int(v) for v in left.split()],
                    [int(v) for v in cons.split()],
                    float(weight.strip(" )")),
                    int(conn),
                )
            )
            continue
        key, value = (part.strip() for part in line.split("=", 1))
        if key.startswith("MF"):
            name_part, rest = value.split(":", 1)
            kind, params = rest.split(",", 1)
            target["mfs"].append((name_part.strip("' "), kind.strip("' "), _num_list(params)))
        elif key == "Range":
            target["range"] = _num_list(value)
        else:
            target[key] = value.strip("'")
    return fis


def _sig(a, c, x):
    z = -a * (x - c)
    return 0.0 if z > 700 else 1.0 / (1.0 + math.exp(z))


def _smf(a, b, x):
    if a >= b:
        return 1.0 if x >= (a + b) / 2 else 0.0
    if x <= a:
        return 0.0
    if x <= (a + b) / 2:
        return 2 * ((x - a) / (b - a)) ** 2
    if x <= b:
        return 1 - 2 * ((x - b) / (b - a)) ** 2
    return 1.0


def _zmf(a, b, x):
    if a >= b:
        return 1.0 if x <= (a + b) / 2 else 0.0
    if x <= a:
        return 1.0
    if x <= (a + b) / 2:
        return 1 - 2 * ((x - a) / (b - a)) ** 2
    if x <= b:
        return 2 * ((x - b) / (b - a)) ** 2
    return 0.0


def mf(kind: str, p: list[float], x: float) -> float:
    """MATLAB's membership functions, from their documented formulas."""
    if kind == "trimf":
        a, b, c = p[:3]
        if x == b:
            return 1.0
        if a < x < b:
            return (x - a) / (b - a)
        if b < x < c:
            return (c - x) / (c - b)
        return 0.0
    if kind == "trapmf":
        a, b, c, d = p[:4]
        up = 1.0 if x >= b else ((x - a) / (b - a) if x > a else 0.0)
        down = 1.0 if x <= c else ((d - x) / (d - c) if x < d else 0.0)
        return min(up, down)
    if kind == "gaussmf":
        s, c = p[:2]
        return math.exp(-((x - c) ** 2) / (2 * s * s))
    if kind == "gauss2mf":
        s1, c1, s2, c2 = p[:4]
        left = math.exp(-((x - c1) ** 2) / (2 * s1 * s1)) if x < c1 else 1.0
        right = math.exp(-((x - c2) ** 2) / (2 * s2 * s2)) if x > c2 else 1.0
        return left * right
    if kind == "gbellmf":
        a, b, c = p[:3]
        return 1.0 / (1.0 + (((x - c) / a) ** 2) ** b)
    if kind == "sigmf":
        return _sig(p[0], p[1], x)
    if kind == "dsigmf":
        return abs(_sig(p[0], p[1], x) - _sig(p[2], p[3], x))
    if kind == "psigmf":
        return _sig(p[0], p[1], x) * _sig(p[2], p[3], x)
    if kind == "smf":
        return _smf(p[0], p[1], x)
    if kind == "zmf":
        return _zmf(p[0], p[1], x)
    if kind == "pimf":
        return _smf(p[0], p[1], x) * _zmf(p[2], p[3], x)
    if kind == "linsmf":
        a, b = p[:2]
        return 0.0 if x < a else 1.0 if x >= b else (x - a) / (b - a)
    if kind == "linzmf":
        a, b = p[:2]
        return 1.0 if x <= a else 0.0 if x > b else (b - x) / (b - a)
    raise ValueError(kind)


def _method(system: dict, key: str, default: str) -> str:
    return system.get(key, "") or default


def evaluate(fis: dict, inputs: list[float]) -> list[float]:
    """evalfis(fis, inputs): one value per output."""
    sys_ = fis["system"]
    sugeno = sys_["Type"].lower() == "sugeno"
    and_m = _method(sys_, "AndMethod", "prod" if sugeno else "min")
    or_m = _method(sys_, "OrMethod", "probor" if sugeno else "max")
    imp = _method(sys_, "ImpMethod", "prod" if sugeno else "min")
    agg = _method(sys_, "AggMethod", "sum" if sugeno else "max")
    defuzz = _method(sys_, "DefuzzMethod", "wtaver" if sugeno else "centroid")
    xs = []
    for v, x in zip(fis["inputs"], inputs):
        lo, hi = v["range"]
        xs.append(min(max(x, lo), hi))
    strengths = []
    for ants, _cons, weight, conn in fis["rules"]:
        degrees = []
        for v, idx, x in zip(fis["inputs"], ants, xs):
            if idx == 0:
                continue
            _, kind, p = v["mfs"][abs(idx) - 1]
            m = mf(kind, p, x)
            degrees.append(1.0 - m if idx < 0 else m)
        if conn == 1:
            f = min(degrees) if and_m == "min" else math.prod(degrees)
        else:
            f = max(degrees) if or_m == "max" else 1.0 - math.prod(1.0 - d for d in degrees)
        strengths.append(f * weight)
    out = []
    for j, v in enumerate(fis["outputs"]):
        lo, hi = v["range"]
        used = [(w, rule[1][j]) for w, rule in zip(strengths, fis["rules"]) if rule[1][j] != 0]
        if sugeno:
            num = den = 0.0
            for w, idx in used:
                _, kind, p = v["mfs"][idx - 1]
                z = p[0] if kind == "constant" else sum(a * x for a, x in zip(p, xs)) + p[len(xs)]
                num += w * z
                den += w
            if den == 0.0:
                out.append((lo + hi) / 2)
            else:
                out.append(num if defuzz == "wtsum" else num / den)
            continue
        grid = [lo + (hi - lo) * k / (SAMPLES - 1) for k in range(SAMPLES)]
        agg_mu = []
        for x in grid:
            implied = []
            for w, idx in used:
                m = mf(v["mfs"][abs(idx) - 1][1], v["mfs"][abs(idx) - 1][2], x)
                m = 1.0 - m if idx < 0 else m  # a negated consequent: the complement
                implied.append(min(w, m) if imp == "min" else w * m)
            if not implied:
                agg_mu.append(0.0)
            elif agg == "max":
                agg_mu.append(max(implied))
            elif agg == "sum":
                agg_mu.append(sum(implied))
            else:
                agg_mu.append(1.0 - math.prod(1.0 - y for y in implied))
        total = sum(agg_mu)
        if total == 0.0:
            out.append((lo + hi) / 2)
            continue
        if defuzz == "centroid":
            out.append(sum(x * y for x, y in zip(grid, agg_mu)) / total)
        elif defuzz == "bisector":
            run = 0.0
            for x, y in zip(grid, agg_mu):
                run += y
                if run >= total / 2:
                    out.append(x)
                    break
        else:
            top = max(agg_mu)
            at = [x for x, y in zip(grid, agg_mu) if y == top]
            if defuzz == "mom":
                out.append(sum(at) / len(at))
            elif defuzz == "som":
                out.append(min(at, key=abs))
            else:
                out.append(max(at, key=abs))
    return out
