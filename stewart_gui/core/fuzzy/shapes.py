"""Membership-function shapes: parameters, validation, scalar and array evaluation.

Parameters follow MATLAB's Fuzzy Logic Toolbox order (so a ``.fis`` file maps one to one):

========== ========= ==========================================================
shape      .fis name parameters
========== ========= ==========================================================
triangle   trimf     a <= b <= c (feet a, c; peak b)
trapezoid  trapmf    a <= b <= c <= d (a = b or c = d: a vertical edge; put the
                     two feet at or beyond the range's end for an open shoulder)
gaussian   gaussmf   sigma > 0, center
gaussian2  gauss2mf  sigma1, center1, sigma2, center2 (1 between the centres; for
                     center1 > center2, MATLAB's product of the two halves)
bell       gbellmf   a (half width) != 0, b (slope) > 0, center
sigmoid    sigmf     a (slope, non-zero), center
dsigmoid   dsigmf    a1, c1, a2, c2: ``|sigmf(a1, c1) - sigmf(a2, c2)|``
psigmoid   psigmf    a1, c1, a2, c2: ``sigmf(a1, c1) * sigmf(a2, c2)``
s          smf       a, b (rises from 0 at a to 1 at b; a >= b: a step at (a + b) / 2)
z          zmf       a, b (falls from 1 at a to 0 at b; a >= b: a step at (a + b) / 2)
pi         pimf      a <= b, c <= d: ``smf(a, b) * zmf(c, d)``
lins       linsmf    a <= b (rises linearly from 0 at a to 1 at b)
linz       linzmf    a <= b (falls linearly from 1 at a to 0 at b)
========== ========= ==========================================================

Sugeno output terms are not membership functions but output functions of the inputs:
``constant`` (``[c]``) and ``linear`` (``[a1 ... an c]``: ``a1 x1 + ... + an xn + c``);
:data:`OUTPUT_FUNCTIONS` lists them and :func:`output_value` evaluates them.

Values at the edges match scikit-fuzzy's generators (``skfuzzy.trimf`` and friends), which
sample these shapes for its control API. Only numpy is imported here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

ScalarMF = Callable[[float], float]


@dataclass(frozen=True)
class Shape:
    """One membership-function family: its parameter names and .fis name."""

    name: str
    fis_name: str
    param_names: tuple[str, ...]
    #: indices of parameters that are x positions (moved by dragging a vertex in the GUI)
    position_params: tuple[int, ...]
    #: parameters spanning [lo, hi] (a new or reshaped term), from its (lo, hi, mid, width)
    defaults: Callable[[float, float, float, float], list[float]]

    def default_params(self, lo: float, hi: float) -> list[float]:
        """Parameters of a term of this shape spanning roughly [lo, hi]."""
        return [float(v) for v in self.defaults(lo, hi, (lo + hi) / 2.0, hi - lo)]


SHAPES: dict[str, Shape] = {
    s.name: s
    for s in (
        Shape("triangle", "trimf", ("a", "b", "c"), (0, 1, 2), lambda lo, hi, m, w: [lo, m, hi]),
        Shape(
            "trapezoid",
            "trapmf",
            ("a", "b", "c", "d"),
            (0, 1, 2, 3),
            lambda lo, hi, m, w: [lo, lo + w / 3, hi - w / 3, hi],
        ),
        Shape("gaussian", "gaussmf", ("sigma", "center"), (1,), lambda lo, hi, m, w: [w / 4, m]),
        Shape(
            "gaussian2",
            "gauss2mf",
            ("sigma1", "center1", "sigma2", "center2"),
            (1, 3),
            lambda lo, hi, m, w: [w / 6, lo + w / 3, w / 6, hi - w / 3],
        ),
        Shape("bell", "gbellmf", ("a", "b", "center"), (2,), lambda lo, hi, m, w: [w / 2, 2.0, m]),
        Shape("sigmoid", "sigmf", ("a", "center"), (1,), lambda lo, hi, m, w: [8.0 / w, m]),
        Shape(
            "dsigmoid",
            "dsigmf",
            ("a1", "c1", "a2", "c2"),
            (1, 3),
            lambda lo, hi, m, w: [12.0 / w, lo + w / 4, 12.0 / w, hi - w / 4],
        ),
        Shape(
            "psigmoid",
            "psigmf",
            ("a1", "c1", "a2", "c2"),
            (1, 3),
            lambda lo, hi, m, w: [12.0 / w, lo + w / 4, -12.0 / w, hi - w / 4],
        ),
        Shape("s", "smf", ("a", "b"), (0, 1), lambda lo, hi, m, w: [lo, hi]),
        Shape("z", "zmf", ("a", "b"), (0, 1), lambda lo, hi, m, w: [lo, hi]),
        Shape(
            "pi",
            "pimf",
            ("a", "b", "c", "d"),
            (0, 1, 2, 3),
            lambda lo, hi, m, w: [lo, lo + w / 3, hi - w / 3, hi],
        ),
        Shape("lins", "linsmf", ("a", "b"), (0, 1), lambda lo, hi, m, w: [lo, hi]),
        Shape("linz", "linzmf", ("a", "b"), (0, 1), lambda lo, hi, m, w: [lo, hi]),
    )
}
FIS_NAMES = {s.fis_name: s.name for s in SHAPES.values()}
#: Sugeno output functions (their .fis names are the same)
OUTPUT_FUNCTIONS = ("constant", "linear")


def output_param_names(shape: str, n_inputs: int) -> tuple[str, ...]:
    """The parameter names of a Sugeno output function over ``n_inputs`` inputs."""
    if shape == "constant":
        return ("c",)
    return (*(f"a{i}" for i in range(1, n_inputs + 1)), "c")


def check_output_params(shape: str, params: Sequence[float], n_inputs: int) -> str | None:
    """Why ``params`` are not a valid Sugeno output function, or None if they are."""
    if shape not in OUTPUT_FUNCTIONS:
        return (
            f"a Sugeno output takes an output function ({', '.join(OUTPUT_FUNCTIONS)}), "
            f"not {shape!r}"
        )
    want = output_param_names(shape, n_inputs)
    if len(params) != len(want):
        return f"{shape} takes {len(want)} parameters ({', '.join(want)}), got {len(params)}"
    if not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in params
    ):
        return f"{shape} parameters must be finite numbers, got {list(params)}"
    if max(abs(v) for v in params) > 1e12:
        return f"{shape} parameters must be within +-1e12, got {list(params)}"
    return None


def default_output_params(shape: str, n_inputs: int, lo: float, hi: float) -> list[float]:
    """A new Sugeno output function: the middle of [lo, hi] (linear: with zero slopes)."""
    mid = (lo + hi) / 2.0
    return [mid] if shape == "constant" else [0.0] * n_inputs + [mid]


def output_value(shape: str, params: Sequence[float], inputs: Sequence[float]) -> float:
    """A Sugeno output function's value at ``inputs`` (params must be valid)."""
    if shape == "constant":
        return float(params[0])
    return float(sum(a * x for a, x in zip(params, inputs)) + params[-1])


def _ordered(p: Sequence[float]) -> bool:
    return all(p[i] <= p[i + 1] for i in range(len(p) - 1))


def check_params(shape: str, params: Sequence[float]) -> str | None:
    """Why ``params`` are not valid for ``shape``, or None if they are."""
    spec = SHAPES.get(shape)
    if spec is None:
        return f"unknown shape {shape!r} (known: {', '.join(SHAPES)})"
    if len(params) != len(spec.param_names):
        return (
            f"{shape} takes {len(spec.param_names)} parameters "
            f"({', '.join(spec.param_names)}), got {len(params)}"
        )
    if not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in params
    ):
        return f"{shape} parameters must be finite numbers, got {list(params)}"
    p = [float(v) for v in params]
    if shape in ("triangle", "trapezoid"):
        if not _ordered(p):
            return f"{shape} parameters out of order: need {' <= '.join(spec.param_names)}, got {p}"
        if p[0] == p[-1]:
            return f"{shape} has zero width (a = {p[-1]} = last foot)"
    elif shape == "gaussian":
        if not (p[0] > 0 and p[0] * p[0] > 0):  # a square that underflows divides by zero
            return f"gaussian sigma must be > 0 (and not vanishingly small), got {p[0]}"
    elif shape == "gaussian2":
        if not (p[0] > 0 and p[2] > 0 and p[0] * p[0] > 0 and p[2] * p[2] > 0):
            return f"gaussian2 sigmas must be > 0 (not vanishingly small), got {p[0]}, {p[2]}"
    elif shape == "bell":
        if p[0] == 0 or p[1] <= 0:
            return f"bell needs a != 0 and b > 0, got a={p[0]}, b={p[1]}"
    elif shape == "sigmoid":
        if p[0] == 0:
            return "sigmoid slope a must not be 0"
    elif shape in ("dsigmoid", "psigmoid"):
        if p[0] == 0 or p[2] == 0:
            return f"{shape} slopes a1 and a2 must not be 0"
    elif shape == "pi":
        if not (p[0] <= p[1] and p[2] <= p[3]):
            return f"pi parameters out of order: need a <= b and c <= d, got {p}"
    elif shape in ("lins", "linz") and not p[0] <= p[1]:
        return f"{shape} parameters out of order: need a <= b, got {p}"
    if max(abs(v) for v in p) > 1e12:
        return f"{shape} parameters must be within +-1e12, got {p}"
    return None


# -- scalar evaluation (the compiled engine's hot path) ------------------------------------


def _tri(a: float, b: float, c: float) -> ScalarMF:
    def mf(x: float) -> float:
        if x == b:
            return 1.0
        if a < x < b:
            return (x - a) / (b - a)
        if b < x < c:
            return (c - x) / (c - b)
        return 0.0

    return mf


def _trap(a: float, b: float, c: float, d: float) -> ScalarMF:
    def mf(x: float) -> float:
        if b <= x <= c:
            return 1.0
        if a < x < b:
            return (x - a) / (b - a)
        if c < x < d:
            return (d - x) / (d - c)
        return 0.0

    return mf


def _gauss(sigma: float, c: float) -> ScalarMF:
    k = -1.0 / (2.0 * sigma * sigma)
    return lambda x: math.exp(k * (x - c) * (x - c))


def _gauss2(s1: float, c1: float, s2: float, c2: float) -> ScalarMF:
    k1, k2 = -1.0 / (2.0 * s1 * s1), -1.0 / (2.0 * s2 * s2)

    def mf(x: float) -> float:  # MATLAB: left half up to c1 times right half from c2
        y = math.exp(k1 * (x - c1) * (x - c1)) if x <= c1 else 1.0
        return y * math.exp(k2 * (x - c2) * (x - c2)) if x >= c2 else y

    return mf


def _bell_value(t: float, b: float) -> float:
    """``1 / (1 + t^(2b))`` for ``t >= 0`` without overflow."""
    if t == 0.0:
        return 1.0
    lg = 2.0 * b * math.log(t)
    if lg > 700.0:
        return 0.0
    return 1.0 / (1.0 + math.exp(lg))


def _bell(a: float, b: float, c: float) -> ScalarMF:
    return lambda x: _bell_value(abs((x - c) / a), b)


def _sig(a: float, c: float, x: float) -> float:
    z = -a * (x - c)
    return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))


def _sigmoid(a: float, c: float) -> ScalarMF:
    return lambda x: _sig(a, c, x)


def _dsigmoid(a1: float, c1: float, a2: float, c2: float) -> ScalarMF:
    return lambda x: abs(_sig(a1, c1, x) - _sig(a2, c2, x))


def _psigmoid(a1: float, c1: float, a2: float, c2: float) -> ScalarMF:
    return lambda x: _sig(a1, c1, x) * _sig(a2, c2, x)


def _s(a: float, b: float) -> ScalarMF:
    m, w = (a + b) / 2.0, b - a
    if a >= b:  # MATLAB: a step at the midpoint
        return lambda x: 1.0 if x >= m else 0.0

    def mf(x: float) -> float:
        if x <= a:
            return 0.0
        if x >= b:
            return 1.0
        if x <= m:
            return 2.0 * ((x - a) / w) ** 2
        return 1.0 - 2.0 * ((x - b) / w) ** 2

    return mf


def _z(a: float, b: float) -> ScalarMF:
    m = (a + b) / 2.0
    if a >= b:  # MATLAB: a step at the midpoint
        return lambda x: 1.0 if x <= m else 0.0
    s = _s(a, b)
    return lambda x: 1.0 - s(x)


def _pi(a: float, b: float, c: float, d: float) -> ScalarMF:
    rise, fall = _s(a, b), _z(c, d)
    return lambda x: rise(x) * fall(x)


def _lins(a: float, b: float) -> ScalarMF:
    def mf(x: float) -> float:
        if x >= b:
            return 1.0
        if x <= a:
            return 0.0
        return (x - a) / (b - a)

    return mf


def _linz(a: float, b: float) -> ScalarMF:
    def mf(x: float) -> float:
        if x <= a:
            return 1.0
        if x >= b:
            return 0.0
        return (b - x) / (b - a)

    return mf


_SCALAR: dict[str, Callable[..., ScalarMF]] = {
    "triangle": _tri,
    "trapezoid": _trap,
    "gaussian": _gauss,
    "gaussian2": _gauss2,
    "bell": _bell,
    "sigmoid": _sigmoid,
    "dsigmoid": _dsigmoid,
    "psigmoid": _psigmoid,
    "s": _s,
    "z": _z,
    "pi": _pi,
    "lins": _lins,
    "linz": _linz,
}


def scalar_mf(shape: str, params: Sequence[float]) -> ScalarMF:
    """A fast ``float -> float`` membership function (params must be valid)."""
    return _SCALAR[shape](*[float(v) for v in params])


# -- array evaluation (output universes, control surfaces, the GUI's plots) ----------------


def _s_array(x: np.ndarray, a: float, b: float) -> np.ndarray:
    m, w = (a + b) / 2.0, b - a
    if a >= b:
        return (x >= m).astype(float)
    y = np.where(x <= m, 2.0 * ((x - a) / w) ** 2, 1.0 - 2.0 * ((x - b) / w) ** 2)
    return np.where(x <= a, 0.0, np.where(x >= b, 1.0, y))


def _z_array(x: np.ndarray, a: float, b: float) -> np.ndarray:
    if a >= b:
        return (x <= (a + b) / 2.0).astype(float)
    return 1.0 - _s_array(x, a, b)


def _sig_array(x: np.ndarray, a: float, c: float) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(np.minimum(-a * (x - c), 700.0)))


def _ramp(x: np.ndarray, a: float, b: float) -> np.ndarray:
    """0 up to a, 1 from b, linear between (a step at a when a == b)."""
    if a == b:
        return (x >= a).astype(float)
    return np.clip((x - a) / (b - a), 0.0, 1.0)


def evaluate_mf(shape: str, params: Sequence[float], x: np.ndarray | float) -> np.ndarray:
    """Membership of ``x`` (any shape of array) in the term ``shape(params)``."""
    x = np.asarray(x, dtype=float)
    p = [float(v) for v in params]
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        return _evaluate(shape, p, x)


def _evaluate(shape: str, p: list[float], x: np.ndarray) -> np.ndarray:
    if shape == "triangle":
        a, b, c = p
        left = (x - a) / (b - a) if b != a else np.zeros_like(x)
        right = (c - x) / (c - b) if c != b else np.zeros_like(x)
        y = np.where((a < x) & (x < b), left, np.where((b < x) & (x < c), right, 0.0))
        return np.where(x == b, 1.0, y)
    if shape == "trapezoid":
        a, b, c, d = p
        left = (x - a) / (b - a) if b != a else np.zeros_like(x)
        right = (d - x) / (d - c) if d != c else np.zeros_like(x)
        y = np.where((a < x) & (x < b), left, np.where((c < x) & (x < d), right, 0.0))
        return np.where((b <= x) & (x <= c), 1.0, y)
    if shape == "gaussian":
        sigma, c = p
        return np.exp(-((x - c) ** 2) / (2.0 * sigma * sigma))
    if shape == "gaussian2":
        s1, c1, s2, c2 = p
        g1 = np.where(x <= c1, np.exp(-((x - c1) ** 2) / (2.0 * s1 * s1)), 1.0)
        return g1 * np.where(x >= c2, np.exp(-((x - c2) ** 2) / (2.0 * s2 * s2)), 1.0)
    if shape == "bell":
        a, b, c = p
        return 1.0 / (1.0 + np.abs((x - c) / a) ** (2.0 * b))
    if shape == "sigmoid":
        return _sig_array(x, *p)
    if shape == "dsigmoid":
        return np.abs(_sig_array(x, p[0], p[1]) - _sig_array(x, p[2], p[3]))
    if shape == "psigmoid":
        return _sig_array(x, p[0], p[1]) * _sig_array(x, p[2], p[3])
    if shape == "s":
        return _s_array(x, *p)
    if shape == "z":
        return _z_array(x, *p)
    if shape == "pi":
        a, b, c, d = p
        return _s_array(x, a, b) * _z_array(x, c, d)
    if shape == "lins":
        return _ramp(x, *p)
    if shape == "linz":
        a, b = p
        return 1.0 - _ramp(x, a, b) if a != b else (x <= a).astype(float)
    raise ValueError(f"unknown shape {shape!r}")


def breakpoints(shape: str, params: Sequence[float]) -> list[float]:
    """x positions where the shape has a kink (piecewise shapes); empty for smooth ones."""
    if shape in ("triangle", "trapezoid"):
        return [float(v) for v in params]
    if shape in ("s", "z"):
        a, b = params
        return [float(a), (a + b) / 2.0, float(b)]
    if shape in ("lins", "linz"):
        return [float(v) for v in params]
    if shape == "pi":
        a, b, c, d = params
        return [float(a), (a + b) / 2.0, float(b), float(c), (c + d) / 2.0, float(d)]
    if shape == "gaussian2":
        return [float(params[1]), float(params[3])]
    return []


def peak(shape: str, params: Sequence[float]) -> tuple[float, float]:
    """The interval where the shape is at (or, for s/z/sigmoid, tends to) its maximum."""
    p = [float(v) for v in params]
    inf = math.inf
    if shape == "triangle":
        return p[1], p[1]
    if shape in ("trapezoid", "pi"):
        return p[1], p[2]
    if shape == "gaussian":
        return p[1], p[1]
    if shape == "gaussian2":
        return min(p[1], p[3]), max(p[1], p[3])
    if shape in ("dsigmoid", "psigmoid"):  # somewhere between (or beyond) the centres
        return -inf, inf
    if shape == "bell":
        return p[2], p[2]
    if shape == "sigmoid":
        return (p[1], inf) if p[0] > 0 else (-inf, p[1])
    if shape in ("s", "lins"):
        return p[1], inf
    if shape in ("z", "linz"):
        return -inf, p[0]
    raise ValueError(f"unknown shape {shape!r}")
