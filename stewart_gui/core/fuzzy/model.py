"""The rule-set model: plain data the GUI edits, saved as versioned JSON.

A rule set is a Mamdani system (output terms are fuzzy sets, defuzzified) or a Sugeno
(Takagi-Sugeno-Kang) one (``settings.kind`` "sugeno": output terms are ``constant`` or
``linear`` functions of the inputs, combined by ``wtaver`` or ``wtsum``).
A :class:`RuleSet` holds input and output :class:`Variable` s (each with a range, a unit and
:class:`Term` s), :class:`Rule` s (clauses over (variable, term) pairs joined by one connective,
each clause optionally negated; one or more consequents; a weight) and the
:class:`InferenceSettings`. Edits are command objects (:mod:`.edits`; the methods here are shorthands for them): each
either leaves the set valid or refuses with :class:`EditRefused`, whose message is the
reason, and leaves the set exactly as it was.
:meth:`RuleSet.validate` reports what is wrong or doubtful, including coverage gaps (input
regions where no rule fires).
"""

from __future__ import annotations

import itertools
import json
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from psygnal import Signal

from stewart_gui.core.fuzzy.shapes import (
    OUTPUT_FUNCTIONS,
    check_output_params,
    check_params,
    evaluate_mf,
    peak,
)

SCHEMA_VERSION = 1

AND_OPS = ("min", "prod")
OR_OPS = ("max", "probor")
IMPLICATIONS = ("min", "prod")
AGGREGATIONS = ("max", "sum", "probor")
DEFUZZIFICATIONS = ("centroid", "bisector", "mom", "som", "lom")
KINDS = ("mamdani", "sugeno")
#: Sugeno output: the firing-weighted average or sum of the rules' output functions
SUGENO_DEFUZZIFICATIONS = ("wtaver", "wtsum")
#: "skfuzzy": scikit-fuzzy's control API (output sets refined where they cross their cut,
#: trapezoidal centroid); "matlab": MATLAB's evalfis (sampled sets, discrete sums).
SEMANTICS = ("skfuzzy", "matlab")
SIGNALS = ("error", "rate", "position")
#: the largest magnitude of a range end or parameter (beyond it sums of moments overflow)
MAX_MAGNITUDE = 1e12
#: the longest variable or term name
MAX_NAME_CHARS = 64
#: the largest rule-set JSON read (characters)
MAX_JSON_CHARS = 5_000_000
#: coverage check: at most this many grid points, else random samples (bounded time)
MAX_COVERAGE_POINTS = 20000


def name_problem(name: Any) -> str | None:
    """Why ``name`` cannot name a variable or term (it must survive .fis and JSON), or None."""
    if not isinstance(name, str):
        return f"a name must be a text, got {type(name).__name__}"
    if not name.strip():
        return "a name must not be empty"
    if name != name.strip():
        return f"a name must not start or end with a space: {name!r}"
    if len(name) > MAX_NAME_CHARS:
        return f"a name may have at most {MAX_NAME_CHARS} characters, got {len(name)}"
    if not name.isprintable():
        return f"a name must not contain line breaks, tabs or control characters: {name!r}"
    if "'" in name:
        return f"a name must not contain a quote (') (.fis quotes names): {name!r}"
    return None


class RuleSetError(ValueError):
    """A rule-set file or dictionary that cannot be read; the message names the problem."""


class EditRefused(ValueError):
    """An edit that would make the rule set invalid; the message is the reason."""


@dataclass
class Term:
    """A linguistic term: ``name`` with a membership ``shape`` and its ``params``."""

    name: str
    shape: str
    params: list[float]


@dataclass
class Variable:
    """An input or output variable over ``range`` = (lo, hi) in ``unit``.

    ``default`` (outputs only) is the value returned when no rule fires; None means the
    middle of the range.
    """

    name: str
    range: tuple[float, float]
    terms: list[Term]
    unit: str = ""
    default: float | None = None

    def term(self, name: str) -> Term:
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(f"variable {self.name!r} has no term {name!r}")

    def term_names(self) -> list[str]:
        return [t.name for t in self.terms]

    @property
    def default_value(self) -> float:
        lo, hi = self.range
        return (lo + hi) / 2.0 if self.default is None else float(self.default)


@dataclass
class Clause:
    """``variable is term`` (or ``is not`` when ``negated``)."""

    variable: str
    term: str
    negated: bool = False


@dataclass
class Consequent:
    """``then variable is term`` (or ``is not``, a complemented output set, when ``negated``:
    MATLAB's negative output index; Mamdani only)."""

    variable: str
    term: str
    negated: bool = False

    @property
    def label(self) -> str:
        """The output set it names: the term, or "not term"."""
        return f"not {self.term}" if self.negated else self.term


@dataclass
class Rule:
    """IF clauses (joined by ``connective``, "and" or "or") THEN consequents, with a weight."""

    antecedents: list[Clause]
    consequents: list[Consequent]
    connective: str = "and"
    weight: float = 1.0

    def describe(self) -> str:
        joiner = f" {self.connective.upper()} "
        ifs = joiner.join(
            f"{c.variable} is {'not ' if c.negated else ''}{c.term}" for c in self.antecedents
        )
        thens = ", ".join(
            f"{c.variable} is {'not ' if c.negated else ''}{c.term}" for c in self.consequents
        )
        w = "" if self.weight == 1.0 else f" (weight {self.weight:g})"
        return f"IF {ifs} THEN {thens}{w}"


@dataclass
class InferenceSettings:
    """The system's kind and inference operators, and the number of output samples.

    For a Sugeno system (``kind`` "sugeno") ``defuzzification`` is "wtaver" or "wtsum";
    implication and aggregation are kept (for .fis round trips) but not used, and
    ``semantics`` and ``output_samples`` do not apply.
    """

    kind: str = "mamdani"
    and_op: str = "min"
    or_op: str = "max"
    implication: str = "min"
    aggregation: str = "max"
    defuzzification: str = "centroid"
    output_samples: int = 101
    semantics: str = "skfuzzy"


@dataclass
class InputBinding:
    """What a controller feeds an input: ``signal`` ("error" = position - set point in mm,
    "rate" = ball velocity in mm/s, "position" in mm) of ``axis`` ("x"/"y"; None for per-axis
    rule sets, which the controller applies to each axis), times ``gain``."""

    signal: str
    axis: str | None = None
    gain: float = 1.0


@dataclass
class Binding:
    """How a controller binds the rule set to the ball.

    ``mode`` "per-axis": one rule set run once per axis; its single output is the tilt that
    pushes the ball toward the axis' negative side (roll for y; minus pitch for x).
    ``mode`` "two-axis": ``outputs`` maps each output variable to "roll" or "pitch".
    ``output_gains`` scales outputs (by name; 1 when absent: a foreign system's output in
    other units, or of the other sign); ``output_limit_deg`` bounds the controller's tilt
    commands (None: no limit of its own).
    """

    mode: str
    inputs: dict[str, InputBinding]
    outputs: dict[str, str] = field(default_factory=dict)
    output_gains: dict[str, float] = field(default_factory=dict)
    output_limit_deg: float | None = None

    def to_dict(self) -> dict:
        d: dict[str, Any] = {
            "mode": self.mode,
            "inputs": {k: vars(b).copy() for k, b in self.inputs.items()},
            "outputs": dict(self.outputs),
        }
        if self.output_gains:
            d["output_gains"] = dict(self.output_gains)
        if self.output_limit_deg is not None:
            d["output_limit_deg"] = self.output_limit_deg
        return d

    @classmethod
    def from_dict(cls, data: Any, where: str = "binding") -> Binding:
        """Parse :meth:`to_dict`'s form; raises :class:`RuleSetError` naming the place."""
        r = _Reader()
        b = r.obj(data, where)
        inputs = {}
        for name, ib in r.obj(b.get("inputs", {}), f"{where}.inputs").items():
            at = f"{where}.inputs.{name}"
            ib = r.obj(ib, at)
            axis = ib.get("axis")
            if axis is not None and not isinstance(axis, str):
                raise RuleSetError(f"{at}.axis: expected a text or null, got {axis!r}")
            inputs[name] = InputBinding(
                r.text(ib, "signal", at), axis, r.num(ib.get("gain", 1.0), f"{at}.gain")
            )
        outputs = r.obj(b.get("outputs", {}), f"{where}.outputs")
        for name, cmd in outputs.items():
            if not isinstance(cmd, str):
                raise RuleSetError(f"{where}.outputs.{name}: expected a text, got {_short(cmd)}")
        gains = {
            name: r.num(g, f"{where}.output_gains.{name}")
            for name, g in r.obj(b.get("output_gains", {}), f"{where}.output_gains").items()
        }
        limit = b.get("output_limit_deg")
        unknown = set(b) - {"mode", "inputs", "outputs", "output_gains", "output_limit_deg"}
        if unknown:
            raise RuleSetError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
        return cls(
            r.text(b, "mode", where),
            inputs,
            dict(outputs),
            gains,
            None if limit is None else r.num(limit, f"{where}.output_limit_deg"),
        )


@dataclass
class Issue:
    """One validation finding. ``severity`` is "error" (cannot run) or "warning"."""

    severity: str
    code: str
    message: str

    def __str__(self) -> str:
        return f"{self.severity}: {self.message}"


@dataclass
class CoverageGap:
    """A connected input region (bounding box, in input order) where no rule fires."""

    box: dict[str, tuple[float, float]]
    samples: int

    def describe(self) -> str:
        parts = ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in self.box.items())
        return f"no rule fires for {parts} ({self.samples} sample points)"


class RuleSet:
    """A Mamdani or Sugeno rule set: inputs, outputs, rules, inference settings (a binding).

    Plain data: :meth:`to_json` / :meth:`from_json` round-trip it exactly. Edit it through
    the methods below; ``changed`` (psygnal) is emitted with the edit's name after each one.
    """

    changed = Signal(str)

    def __init__(
        self,
        name: str,
        inputs: list[Variable],
        outputs: list[Variable],
        rules: list[Rule],
        settings: InferenceSettings | None = None,
        *,
        description: str = "",
        binding: Binding | None = None,
    ) -> None:
        self.name = name
        self.description = description
        self.inputs = inputs
        self.outputs = outputs
        self.rules = rules
        self.settings = settings or InferenceSettings()
        self.binding = binding

    # -- lookup -----------------------------------------------------------------------------

    def variable(self, name: str) -> Variable:
        for v in itertools.chain(self.inputs, self.outputs):
            if v.name == name:
                return v
        raise KeyError(f"no variable named {name!r}")

    def is_input(self, name: str) -> bool:
        return any(v.name == name for v in self.inputs)

    @property
    def is_sugeno(self) -> bool:
        return self.settings.kind == "sugeno"

    def copy(self) -> RuleSet:
        return RuleSet.from_dict(self.to_dict())

    def take_contents(self, other: RuleSet) -> None:
        """Become ``other`` (its parts, not copies); used by edits after checking a copy."""
        for attr in ("name", "description", "inputs", "outputs", "rules", "settings", "binding"):
            setattr(self, attr, getattr(other, attr))

    def apply(self, edit) -> None:
        """Apply an :class:`~.edits.Edit` (all or nothing)."""
        edit.apply(self)

    def __repr__(self) -> str:
        return (
            f"RuleSet({self.name!r}, inputs={[v.name for v in self.inputs]}, "
            f"outputs={[v.name for v in self.outputs]}, rules={len(self.rules)})"
        )

    # -- validation -------------------------------------------------------------------------

    def validate(self, *, coverage: bool = True) -> list[Issue]:
        """Everything wrong (errors) or doubtful (warnings), errors first."""
        issues: list[Issue] = []
        err = lambda code, msg: issues.append(Issue("error", code, msg))
        warn = lambda code, msg: issues.append(Issue("warning", code, msg))
        names = [v.name for v in itertools.chain(self.inputs, self.outputs)]
        for n in sorted({n for n in names if names.count(n) > 1}):
            err("duplicate-name", f"two variables are named {n!r}")
        if not self.inputs:
            err("no-inputs", "the rule set has no inputs")
        if not self.outputs:
            err("no-outputs", "the rule set has no outputs")
        sugeno = self.settings.kind == "sugeno"
        for v in itertools.chain(self.inputs, self.outputs):
            for n in [v.name, *v.term_names()]:
                why = name_problem(n)
                if why:
                    err("name", f"{v.name!r}: {why}" if n != v.name else why)
            lo, hi = v.range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                err("range", f"{v.name}: range must be finite with lo < hi, got [{lo}, {hi}]")
                continue
            if max(abs(lo), abs(hi)) > MAX_MAGNITUDE or hi - lo < 1e-9 * max(abs(lo), abs(hi)):
                err(
                    "range",
                    f"{v.name}: range must lie within +-{MAX_MAGNITUDE:g} and not be vanishingly "
                    f"narrow, got [{lo:g}, {hi:g}]",
                )
                continue
            tnames = v.term_names()
            for n in sorted({n for n in tnames if tnames.count(n) > 1}):
                err("duplicate-name", f"{v.name}: two terms are named {n!r}")
            if not v.terms:
                err("no-terms", f"{v.name} has no terms")
            grid = np.linspace(lo, hi, 401)
            functions = sugeno and not self.is_input(v.name)
            for t in v.terms:
                if functions:
                    why = check_output_params(t.shape, t.params, len(self.inputs))
                    if why:
                        err("params", f"{v.name}.{t.name}: {why}")
                    continue
                if t.shape in OUTPUT_FUNCTIONS:
                    where = "an input" if self.is_input(v.name) else "a Mamdani output"
                    err(
                        "params",
                        f"{v.name}.{t.name}: {t.shape} is a Sugeno output function, "
                        f"not a membership function of {where}",
                    )
                    continue
                why = check_params(t.shape, t.params)
                if why:
                    err("params", f"{v.name}.{t.name}: {why}")
                    continue
                p_lo, p_hi = peak(t.shape, t.params)
                if p_hi >= lo and p_lo <= hi:
                    continue
                if float(np.max(evaluate_mf(t.shape, t.params, grid))) <= 1e-9:
                    err(
                        "outside-range",
                        f"{v.name}.{t.name} lies outside the range "
                        f"[{lo:g}, {hi:g}]: it is zero everywhere in it",
                    )
                else:
                    warn(
                        "outside-range",
                        f"{v.name}.{t.name} peaks outside the range [{lo:g}, {hi:g}]",
                    )
        for o in self.outputs:
            if o.default is not None and not o.range[0] <= o.default <= o.range[1]:
                err("default", f"{o.name}: default {o.default} is outside its range")
        for i, rule in enumerate(self.rules, start=1):
            for msg in self._rule_problems(rule):
                err("rule", f"rule {i}: {msg}")
        issues.extend(self._settings_issues())
        issues.extend(self._binding_issues())
        if not self.rules:
            err("no-rules", "the rule set has no rules")
        if coverage and not any(i.severity == "error" for i in issues):
            for gap in self.coverage_gaps():
                warn("coverage-gap", gap.describe())
        issues.sort(key=lambda i: i.severity != "error")
        return issues

    def errors(self) -> list[Issue]:
        return [i for i in self.validate(coverage=False) if i.severity == "error"]

    def _rule_problems(self, rule: Rule) -> list[str]:
        out = []
        if not rule.antecedents:
            out.append("has no IF clause")
        if not rule.consequents:
            out.append("has no THEN clause")
        if rule.connective not in ("and", "or"):
            out.append(f"connective must be 'and' or 'or', got {rule.connective!r}")
        if not (isinstance(rule.weight, (int, float)) and 0.0 <= rule.weight <= 1.0):
            out.append(f"weight must be in [0, 1], got {rule.weight!r}")
        named: set[str] = set()
        for c in rule.antecedents:
            out.extend(self._ref_problems(c.variable, c.term, want_input=True))
            if c.variable in named:  # .fis has one place per input in a rule
                out.append(f"names input {c.variable!r} twice")
            named.add(c.variable)
        seen = set()
        for k in rule.consequents:
            out.extend(self._ref_problems(k.variable, k.term, want_input=False))
            if k.negated and self.settings.kind == "sugeno":
                out.append(f"negates {k.variable!r}: a Sugeno output function has no complement")
            if k.variable in seen:
                out.append(f"names output {k.variable!r} twice")
            seen.add(k.variable)
        return out

    def _ref_problems(self, var: str, term: str, *, want_input: bool) -> list[str]:
        pool = self.inputs if want_input else self.outputs
        kind = "input" if want_input else "output"
        matches = [v for v in pool if v.name == var]
        if not matches:
            return [f"names unknown {kind} variable {var!r}"]
        if term not in matches[0].term_names():
            return [
                f"names unknown term {term!r} of {var!r} "
                f"(terms: {', '.join(matches[0].term_names())})"
            ]
        return []

    def _settings_issues(self) -> list[Issue]:
        s, out = self.settings, []
        sugeno = s.kind == "sugeno"
        for attr, allowed in (
            ("kind", KINDS),
            ("and_op", AND_OPS),
            ("or_op", OR_OPS),
            ("implication", IMPLICATIONS),
            ("aggregation", AGGREGATIONS),
            ("defuzzification", SUGENO_DEFUZZIFICATIONS if sugeno else DEFUZZIFICATIONS),
            ("semantics", SEMANTICS),
        ):
            if getattr(s, attr) not in allowed:
                out.append(
                    Issue(
                        "error",
                        "settings",
                        f"{attr} must be one of {', '.join(allowed)}, got {getattr(s, attr)!r}",
                    )
                )
        if not (isinstance(s.output_samples, int) and 3 <= s.output_samples <= 100001):
            out.append(
                Issue(
                    "error",
                    "settings",
                    f"output_samples must be an integer in [3, 100001], got {s.output_samples!r}",
                )
            )
        if (
            not sugeno
            and s.semantics == "skfuzzy"
            and (s.implication != "min" or s.aggregation != "max")
        ):
            out.append(
                Issue(
                    "error",
                    "settings",
                    "scikit-fuzzy semantics supports only "
                    "implication 'min' and aggregation 'max'; use semantics 'matlab'",
                )
            )
        return out

    def _binding_issues(self) -> list[Issue]:
        b = self.binding
        if b is None:
            return []
        out = []
        bad = lambda msg: out.append(Issue("error", "binding", msg))
        if b.mode not in ("per-axis", "two-axis"):
            bad(f"binding mode must be 'per-axis' or 'two-axis', got {b.mode!r}")
        for name, ib in b.inputs.items():
            if not self.is_input(name):
                bad(f"binding names unknown input {name!r}")
            if ib.signal not in SIGNALS:
                bad(f"binding of {name!r}: signal must be one of {', '.join(SIGNALS)}")
            if b.mode == "two-axis" and ib.axis not in ("x", "y"):
                bad(f"binding of {name!r}: a two-axis rule set needs axis 'x' or 'y'")
        for name, ib in b.inputs.items():
            if not (math.isfinite(ib.gain) and ib.gain != 0.0 and abs(ib.gain) <= MAX_MAGNITUDE):
                bad(f"binding of {name!r}: gain must be a finite non-zero number, got {ib.gain}")
        for name, g in b.output_gains.items():
            if name not in [o.name for o in self.outputs]:
                bad(f"binding scales unknown output {name!r}")
            if not (math.isfinite(g) and g != 0.0 and abs(g) <= MAX_MAGNITUDE):
                bad(f"binding of output {name!r}: scale must be a finite non-zero number, got {g}")
        lim = b.output_limit_deg
        if lim is not None and not (math.isfinite(lim) and 0.0 < lim <= 90.0):
            bad(f"binding: output limit must be in (0, 90] degrees, got {lim}")
        for v in self.inputs:
            if v.name not in b.inputs:
                bad(f"binding does not say what feeds input {v.name!r}")
        if b.mode == "per-axis" and len(self.outputs) != 1:
            bad("a per-axis rule set must have exactly one output")
        if b.mode == "two-axis":
            for name, cmd in b.outputs.items():
                if cmd not in ("roll", "pitch"):
                    bad(f"binding of output {name!r} must be 'roll' or 'pitch', got {cmd!r}")
            if sorted(b.outputs.values()) != ["pitch", "roll"] or any(
                n not in [o.name for o in self.outputs] for n in b.outputs
            ):
                bad("a two-axis binding must map one output each to 'roll' and 'pitch'")
        return out

    # -- coverage ---------------------------------------------------------------------------

    def firing_at(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Largest rule activation (firing strength times weight) at the given input arrays."""
        shape = np.broadcast(*values.values()).shape
        best = np.zeros(shape)
        cache: dict[tuple[str, str], np.ndarray] = {}
        for rule in self.rules:
            strengths = []
            for c in rule.antecedents:
                key = (c.variable, c.term)
                if key not in cache:
                    t = self.variable(c.variable).term(c.term)
                    cache[key] = evaluate_mf(t.shape, t.params, values[c.variable])
                mu = cache[key]
                strengths.append(1.0 - mu if c.negated else mu)
            if rule.connective == "and":
                f = (
                    np.minimum.reduce(strengths)
                    if self.settings.and_op == "min"
                    else np.multiply.reduce(strengths)
                )
            else:
                f = (
                    np.maximum.reduce(strengths)
                    if self.settings.or_op == "max"
                    else 1.0 - np.multiply.reduce([1.0 - s for s in strengths])
                )
            best = np.maximum(best, f * rule.weight)
        return best

    def firing_on_grid(self, points_per_axis: int) -> tuple[list[np.ndarray], np.ndarray]:
        """Largest rule firing strength on a grid over the inputs: (axes, array)."""
        axes = [np.linspace(v.range[0], v.range[1], points_per_axis) for v in self.inputs]
        mesh = np.meshgrid(*axes, indexing="ij")
        return axes, self.firing_at({v.name: m for v, m in zip(self.inputs, mesh)})

    def coverage_gaps(self, points_per_axis: int | None = None) -> list[CoverageGap]:
        """Connected regions of a sample grid over the inputs where no rule fires.

        Bounded: the grid has at most :data:`MAX_COVERAGE_POINTS` points; with so many inputs
        that a grid of 3 points per axis would exceed that, that many points are checked
        instead (the box's corners while they are few, then seeded random points) and the
        points where no rule fires are reported as one gap.
        """
        if not self.inputs or self.errors():
            return []
        d = len(self.inputs)
        n = points_per_axis or max(5, min(61, round(4000 ** (1 / d))))
        while n > 3 and n**d > MAX_COVERAGE_POINTS:
            n -= 1
        if n**d > MAX_COVERAGE_POINTS:
            return self._sampled_gaps()
        axes, best = self.firing_on_grid(n)
        mask = best <= 1e-9
        gaps = []
        seen = np.zeros_like(mask)
        for start in zip(*np.nonzero(mask)):
            if seen[start]:
                continue
            seen[start] = True
            queue, cells = deque([start]), []
            while queue:
                cell = queue.popleft()
                cells.append(cell)
                for dim in range(len(cell)):
                    for step in (-1, 1):
                        moved = list(cell)
                        moved[dim] += step
                        nb = tuple(moved)
                        if 0 <= nb[dim] < n and mask[nb] and not seen[nb]:
                            seen[nb] = True
                            queue.append(nb)
            idx = np.array(cells)
            box = {
                v.name: (float(axes[d][idx[:, d].min()]), float(axes[d][idx[:, d].max()]))
                for d, v in enumerate(self.inputs)
            }
            gaps.append(CoverageGap(box, len(cells)))
        return gaps

    def _sampled_gaps(self) -> list[CoverageGap]:
        rng = np.random.default_rng(0)
        d = len(self.inputs)
        corners = 2**d if 2**d <= MAX_COVERAGE_POINTS // 4 else 0  # gaps hide in corners
        bits = (np.arange(corners)[:, None] >> np.arange(d)[None, :]) & 1
        values = {
            v.name: np.concatenate(
                [
                    np.where(bits[:, k] == 1, v.range[1], v.range[0]),
                    rng.uniform(v.range[0], v.range[1], MAX_COVERAGE_POINTS - corners),
                ]
            )
            for k, v in enumerate(self.inputs)
        }
        mask = self.firing_at(values) <= 1e-9
        if not mask.any():
            return []
        box = {name: (float(a[mask].min()), float(a[mask].max())) for name, a in values.items()}
        return [CoverageGap(box, int(mask.sum()))]

    # -- edits (shorthands for the command objects in .edits) -----------------------------

    def set_params(
        self, variable: str, term: str, params: list[float], shape: str | None = None
    ) -> None:
        """Give a term new parameters (and optionally a new shape)."""
        from stewart_gui.core.fuzzy.edits import SetParams

        SetParams(variable, term, params, shape).apply(self)

    def move_vertex(self, variable: str, term: str, index: int, x: float) -> None:
        """Move parameter ``index`` of a term (a foot, a peak, a centre) to ``x``."""
        from stewart_gui.core.fuzzy.edits import MoveVertex

        MoveVertex(variable, term, index, x).apply(self)

    def add_term(self, variable: str, term: Term) -> None:
        from stewart_gui.core.fuzzy.edits import AddTerm

        AddTerm(variable, term).apply(self)

    def remove_term(self, variable: str, term: str) -> None:
        """Remove a term; refused while a rule uses it (the reason lists those rules)."""
        from stewart_gui.core.fuzzy.edits import RemoveTerm

        RemoveTerm(variable, term).apply(self)

    def rename_term(self, variable: str, old: str, new: str) -> None:
        """Rename a term and every rule clause that names it."""
        from stewart_gui.core.fuzzy.edits import RenameTerm

        RenameTerm(variable, old, new).apply(self)

    def set_range(self, variable: str, lo: float, hi: float) -> None:
        from stewart_gui.core.fuzzy.edits import SetRange

        SetRange(variable, lo, hi).apply(self)

    def add_rule(self, rule: Rule, index: int | None = None) -> None:
        from stewart_gui.core.fuzzy.edits import AddRule

        AddRule(rule, index).apply(self)

    def replace_rule(self, index: int, rule: Rule) -> None:
        """Replace rule ``index`` (0-based)."""
        from stewart_gui.core.fuzzy.edits import ReplaceRule

        ReplaceRule(index, rule).apply(self)

    def remove_rule(self, index: int) -> None:
        from stewart_gui.core.fuzzy.edits import RemoveRule

        RemoveRule(index).apply(self)

    def set_gain(self, variable: str, gain: float) -> None:
        """Change the gain by which the controller scales an input (e.g. Fuzzy PD's kp, kd)."""
        from stewart_gui.core.fuzzy.edits import SetGain

        SetGain(variable, gain).apply(self)

    def set_setting(self, name: str, value: Any) -> None:
        """Change one inference setting (``and_op``, ``defuzzification``, ...)."""
        from stewart_gui.core.fuzzy.edits import SetSetting

        SetSetting(name, value).apply(self)

    # -- JSON -------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        def var(v: Variable) -> dict:
            d: dict[str, Any] = {
                "name": v.name,
                "range": [v.range[0], v.range[1]],
                "unit": v.unit,
                "terms": [
                    {"name": t.name, "shape": t.shape, "params": list(t.params)} for t in v.terms
                ],
            }
            if v.default is not None:
                d["default"] = v.default
            return d

        d: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "description": self.description,
            "inputs": [var(v) for v in self.inputs],
            "outputs": [var(v) for v in self.outputs],
            "rules": [
                {
                    "if": [
                        {"variable": c.variable, "term": c.term, "not": c.negated}
                        for c in r.antecedents
                    ],
                    "connective": r.connective,
                    "then": [
                        {
                            "variable": c.variable,
                            "term": c.term,
                            **({"not": True} if c.negated else {}),
                        }
                        for c in r.consequents
                    ],
                    "weight": r.weight,
                }
                for r in self.rules
            ],
            "settings": vars(self.settings).copy(),
        }
        if self.binding is not None:
            d["binding"] = self.binding.to_dict()
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False) + "\n"

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json(), encoding="utf-8")

    @classmethod
    def from_json(cls, text: str) -> RuleSet:
        """Parse a rule set; raises :class:`RuleSetError` naming what is wrong and where."""
        if len(text) > MAX_JSON_CHARS:
            raise RuleSetError(f"too large for a rule set ({len(text)} characters)")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RuleSetError(
                f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
            ) from None
        except RecursionError:
            raise RuleSetError("not a rule set: nested too deeply") from None
        except ValueError as exc:  # e.g. an integer too long to convert
            raise RuleSetError(f"not valid JSON: {exc}") from None
        return cls.from_dict(data)

    @classmethod
    def load(cls, path: str | Path) -> RuleSet:
        path = Path(path)
        try:
            if path.stat().st_size > MAX_JSON_CHARS * 4:
                raise RuleSetError(f"too large for a rule set ({path.stat().st_size} bytes)")
            return cls.from_json(path.read_text(encoding="utf-8"))
        except RuleSetError as exc:
            raise RuleSetError(f"{path}: {exc}") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise RuleSetError(f"{path}: cannot read it: {exc}") from None

    @classmethod
    def from_dict(cls, data: Any) -> RuleSet:
        r = _Reader()
        data = r.obj(data, "rule set")
        version = data.get("schema_version")
        if version != SCHEMA_VERSION:
            raise RuleSetError(f"schema_version must be {SCHEMA_VERSION}, got {version!r}")
        s = r.obj(data.get("settings", {}), "settings")
        defaults = InferenceSettings()
        unknown = set(s) - set(vars(defaults))
        if unknown:
            raise RuleSetError(f"settings: unknown key(s) {', '.join(sorted(unknown))}")
        for k, v in s.items():
            want = type(getattr(defaults, k))
            if type(v) is not want:
                raise RuleSetError(f"settings.{k}: expected a {want.__name__}, got {v!r}")
        settings = InferenceSettings(**{k: s.get(k, getattr(defaults, k)) for k in vars(defaults)})
        binding = Binding.from_dict(data["binding"]) if "binding" in data else None
        rules = []
        for i, rd in enumerate(r.arr(data, "rules", "rule set")):
            where = f"rules[{i}]"
            rd = r.obj(rd, where)
            conn = rd.get("connective", "and")
            if not isinstance(conn, str):
                raise RuleSetError(f"{where}.connective: expected a text, got {conn!r}")
            ants = [
                Clause(
                    r.text(c, "variable", f"{where}.if[{j}]"),
                    r.text(c, "term", f"{where}.if[{j}]"),
                    r.flag(c.get("not", False), f"{where}.if[{j}].not"),
                )
                for j, c in enumerate(r.objs(rd, "if", where))
            ]
            cons = [
                Consequent(
                    r.text(c, "variable", f"{where}.then[{j}]"),
                    r.text(c, "term", f"{where}.then[{j}]"),
                    r.flag(c.get("not", False), f"{where}.then[{j}].not"),
                )
                for j, c in enumerate(r.objs(rd, "then", where))
            ]
            rules.append(Rule(ants, cons, conn, r.num(rd.get("weight", 1.0), f"{where}.weight")))
        return cls(
            r.text(data, "name", "rule set"),
            [
                r.variable(v, f"inputs[{i}]")
                for i, v in enumerate(r.arr(data, "inputs", "rule set"))
            ],
            [
                r.variable(v, f"outputs[{i}]")
                for i, v in enumerate(r.arr(data, "outputs", "rule set"))
            ],
            rules,
            settings,
            description=r.text({"d": data.get("description", "")}, "d", "rule set.description"),
            binding=binding,
        )


class _Reader:
    """Small typed accessors that name the place of a problem in the message."""

    def obj(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise RuleSetError(f"{where}: expected an object, got {type(value).__name__}")
        return value

    def arr(self, d: dict, key: str, where: str) -> list:
        if key not in d:
            raise RuleSetError(f"{where}: missing {key!r}")
        if not isinstance(d[key], list):
            raise RuleSetError(f"{where}.{key}: expected a list")
        return d[key]

    def objs(self, d: dict, key: str, where: str) -> list[dict]:
        return [self.obj(v, f"{where}.{key}[{i}]") for i, v in enumerate(self.arr(d, key, where))]

    def text(self, d: dict, key: str, where: str) -> str:
        if not isinstance(d.get(key), str):
            raise RuleSetError(f"{where}: missing or non-text {key!r}")
        return d[key]

    def num(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RuleSetError(f"{where}: expected a number, got {_short(value)}")
        try:
            return float(value)
        except OverflowError:
            raise RuleSetError(f"{where}: number too large: {_short(value)}") from None

    def flag(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise RuleSetError(f"{where}: expected true or false, got {_short(value)}")
        return value

    def variable(self, v: Any, where: str) -> Variable:
        v = self.obj(v, where)
        rng = self.arr(v, "range", where)
        if len(rng) != 2:
            raise RuleSetError(f"{where}.range: expected [lo, hi]")
        terms = []
        for j, t in enumerate(self.objs(v, "terms", where)):
            tw = f"{where}.terms[{j}]"
            params = [self.num(p, f"{tw}.params") for p in self.arr(t, "params", tw)]
            terms.append(Term(self.text(t, "name", tw), self.text(t, "shape", tw), params))
        default = v.get("default")
        unit = v.get("unit", "")
        if not isinstance(unit, str):
            raise RuleSetError(f"{where}.unit: expected a text, got {_short(unit)}")
        return Variable(
            self.text(v, "name", where),
            (self.num(rng[0], f"{where}.range"), self.num(rng[1], f"{where}.range")),
            terms,
            unit,
            None if default is None else self.num(default, f"{where}.default"),
        )


def _short(value: Any) -> str:
    """A bounded repr for messages (a mutated file may hold huge values)."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):
        return f"a {type(value).__name__}"
    return text if len(text) <= 60 else text[:57] + "..."
