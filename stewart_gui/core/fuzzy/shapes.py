"""Membership-function shapes: parameters, validation, scalar and array evaluation.

Parameters follow MATLAB's Fuzzy Logic Toolbox order (so a ``.fis`` file maps one to one):

========== ========= ==========================================================
shape      .fis name parameters
========== ========= ==========================================================
triangle   trimf     a <= b <= c (feet a, c; peak b)
trapezoid  trapmf    a <= b <= c <= d (a = b or c = d: a vertical edge; put the
                     two feet at or beyond the range's end for an open shoulder)
gaussian   gaussmf   sigma > 0, center
gaussian2  gauss2mf  sigma1, center1, sigma2, center2 (center1 <= center2)
bell       gbellmf   a (half width) > 0, b (slope) > 0, center
sigmoid    sigmf     a (slope, non-zero), center
s          smf       a < b (rises from 0 at a to 1 at b)
z          zmf       a < b (falls from 1 at a to 0 at b)
pi         pimf      a < b <= c < d
========== ========= ==========================================================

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


SHAPES: dict[str, Shape] = {
    s.name: s
    for s in (
        Shape("triangle", "trimf", ("a", "b", "c"), (0, 1, 2)),
        Shape("trapezoid", "trapmf", ("a", "b", "c", "d"), (0, 1, 2, 3)),
        Shape("gaussian", "gaussmf", ("sigma", "center"), (1,)),
        Shape("gaussian2", "gauss2mf", ("sigma1", "center1", "sigma2", "center2"), (1, 3)),
        Shape("bell", "gbellmf", ("a", "b", "center"), (2,)),
        Shape("sigmoid", "sigmf", ("a", "center"), (1,)),
        Shape("s", "smf", ("a", "b"), (0, 1)),
        Shape("z", "zmf", ("a", "b"), (0, 1)),
        Shape("pi", "pimf", ("a", "b", "c", "d"), (0, 1, 2, 3)),
    )
}
FIS_NAMES = {s.fis_name: s.name for s in SHAPES.values()}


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
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in params):
        return f"{shape} parameters must be finite numbers, got {list(params)}"
    p = [float(v) for v in params]
    if shape in ("triangle", "trapezoid"):
        if not _ordered(p):
            return f"{shape} parameters out of order: need {' <= '.join(spec.param_names)}, got {p}"
        if p[0] == p[-1]:
            return f"{shape} has zero width (a = {p[-1]} = last foot)"
    elif shape == "gaussian":
        if p[0] <= 0:
            return f"gaussian sigma must be > 0, got {p[0]}"
    elif shape == "gaussian2":
        if p[0] <= 0 or p[2] <= 0:
            return f"gaussian2 sigmas must be > 0, got {p[0]} and {p[2]}"
        if p[1] > p[3]:
            return f"gaussian2 centers out of order: need center1 <= center2, got {p[1]} > {p[3]}"
    elif shape == "bell":
        if p[0] <= 0 or p[1] <= 0:
            return f"bell needs a > 0 and b > 0, got a={p[0]}, b={p[1]}"
    elif shape == "sigmoid":
        if p[0] == 0:
            return "sigmoid slope a must not be 0"
    elif shape in ("s", "z"):
        if not p[0] < p[1]:
            return f"{shape} parameters out of order: need a < b, got {p}"
    elif shape == "pi":
        if not (p[0] < p[1] <= p[2] < p[3]):
            return f"pi parameters out of order: need a < b <= c < d, got {p}"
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

    def mf(x: float) -> float:
        if x <= c1:
            return math.exp(k1 * (x - c1) * (x - c1))
        if x > c2:
            return math.exp(k2 * (x - c2) * (x - c2))
        return 1.0

    return mf


def _bell(a: float, b: float, c: float) -> ScalarMF:
    return lambda x: 1.0 / (1.0 + abs((x - c) / a) ** (2.0 * b))


def _sigmoid(a: float, c: float) -> ScalarMF:
    def mf(x: float) -> float:
        z = -a * (x - c)
        return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))

    return mf


def _s(a: float, b: float) -> ScalarMF:
    m, w = (a + b) / 2.0, b - a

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
    s = _s(a, b)
    return lambda x: 1.0 - s(x)


def _pi(a: float, b: float, c: float, d: float) -> ScalarMF:
    rise, fall = _s(a, b), _z(c, d)
    return lambda x: rise(x) * fall(x)


_SCALAR: dict[str, Callable[..., ScalarMF]] = {
    "triangle": _tri,
    "trapezoid": _trap,
    "gaussian": _gauss,
    "gaussian2": _gauss2,
    "bell": _bell,
    "sigmoid": _sigmoid,
    "s": _s,
    "z": _z,
    "pi": _pi,
}


def scalar_mf(shape: str, params: Sequence[float]) -> ScalarMF:
    """A fast ``float -> float`` membership function (params must be valid)."""
    return _SCALAR[shape](*[float(v) for v in params])


# -- array evaluation (output universes, control surfaces, the GUI's plots) ----------------


def _s_array(x: np.ndarray, a: float, b: float) -> np.ndarray:
    m, w = (a + b) / 2.0, b - a
    y = np.where(x <= m, 2.0 * ((x - a) / w) ** 2, 1.0 - 2.0 * ((x - b) / w) ** 2)
    return np.where(x <= a, 0.0, np.where(x >= b, 1.0, y))


def evaluate_mf(shape: str, params: Sequence[float], x: np.ndarray | float) -> np.ndarray:
    """Membership of ``x`` (any shape of array) in the term ``shape(params)``."""
    x = np.asarray(x, dtype=float)
    p = [float(v) for v in params]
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
        g1 = np.exp(-((x - c1) ** 2) / (2.0 * s1 * s1))
        g2 = np.exp(-((x - c2) ** 2) / (2.0 * s2 * s2))
        return np.where(x <= c1, g1, np.where(x > c2, g2, 1.0))
    if shape == "bell":
        a, b, c = p
        return 1.0 / (1.0 + np.abs((x - c) / a) ** (2.0 * b))
    if shape == "sigmoid":
        a, c = p
        return 1.0 / (1.0 + np.exp(np.minimum(-a * (x - c), 700.0)))
    if shape == "s":
        return _s_array(x, *p)
    if shape == "z":
        return 1.0 - _s_array(x, *p)
    if shape == "pi":
        a, b, c, d = p
        return _s_array(x, a, b) * (1.0 - _s_array(x, c, d))
    raise ValueError(f"unknown shape {shape!r}")


def breakpoints(shape: str, params: Sequence[float]) -> list[float]:
    """x positions where the shape has a kink (piecewise shapes); empty for smooth ones."""
    if shape in ("triangle", "trapezoid"):
        return [float(v) for v in params]
    if shape in ("s", "z"):
        a, b = params
        return [float(a), (a + b) / 2.0, float(b)]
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
        return p[1], p[3]
    if shape == "bell":
        return p[2], p[2]
    if shape == "sigmoid":
        return (p[1], inf) if p[0] > 0 else (-inf, p[1])
    if shape == "s":
        return p[1], inf
    if shape == "z":
        return -inf, p[0]
    raise ValueError(f"unknown shape {shape!r}")
