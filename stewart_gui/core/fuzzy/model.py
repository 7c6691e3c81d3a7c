"""The rule-set model: plain data the GUI edits, saved as versioned JSON.

A :class:`RuleSet` holds input and output :class:`Variable` s (each with a range, a unit and
:class:`Term` s), :class:`Rule` s (clauses over (variable, term) pairs joined by one connective,
each clause optionally negated; one or more consequents; a weight) and the
:class:`InferenceSettings`. Edits are methods: each either leaves the set valid or refuses with
:class:`EditRefused`, whose message is the reason, and leaves the set as it was.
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

from stewart_gui.core.fuzzy.shapes import check_params, evaluate_mf, peak

SCHEMA_VERSION = 1

AND_OPS = ("min", "prod")
OR_OPS = ("max", "probor")
IMPLICATIONS = ("min", "prod")
AGGREGATIONS = ("max", "sum", "probor")
DEFUZZIFICATIONS = ("centroid", "bisector", "mom", "som", "lom")
#: "skfuzzy": scikit-fuzzy's control API (output sets refined where they cross their cut,
#: trapezoidal centroid); "matlab": MATLAB's evalfis (sampled sets, discrete sums).
SEMANTICS = ("skfuzzy", "matlab")
SIGNALS = ("error", "rate", "position")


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
    """``then variable is term``."""

    variable: str
    term: str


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
        thens = ", ".join(f"{c.variable} is {c.term}" for c in self.consequents)
        w = "" if self.weight == 1.0 else f" (weight {self.weight:g})"
        return f"IF {ifs} THEN {thens}{w}"


@dataclass
class InferenceSettings:
    """Mamdani inference operators and the number of output samples."""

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
    """

    mode: str
    inputs: dict[str, InputBinding]
    outputs: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "mode": self.mode,
            "inputs": {k: vars(b).copy() for k, b in self.inputs.items()},
            "outputs": dict(self.outputs),
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "binding") -> Binding:
        """Parse :meth:`to_dict`'s form; raises :class:`RuleSetError` naming the place."""
        r = _Reader()
        b = r.obj(data, where)
        inputs = {}
        for name, ib in r.obj(b.get("inputs", {}), f"{where}.inputs").items():
            at = f"{where}.inputs.{name}"
            ib = r.obj(ib, at)
            inputs[name] = InputBinding(
                r.text(ib, "signal", at), ib.get("axis"), r.num(ib.get("gain", 1.0), f"{at}.gain")
            )
        return cls(
            r.text(b, "mode", where), inputs, dict(r.obj(b.get("outputs", {}), f"{where}.outputs"))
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
    """A Mamdani rule set: inputs, outputs, rules, inference settings (and a binding).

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

    def copy(self) -> RuleSet:
        return RuleSet.from_dict(self.to_dict())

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
        for v in itertools.chain(self.inputs, self.outputs):
            lo, hi = v.range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                err("range", f"{v.name}: range must be finite with lo < hi, got [{lo}, {hi}]")
                continue
            tnames = v.term_names()
            for n in sorted({n for n in tnames if tnames.count(n) > 1}):
                err("duplicate-name", f"{v.name}: two terms are named {n!r}")
            if not v.terms:
                err("no-terms", f"{v.name} has no terms")
            grid = np.linspace(lo, hi, 401)
            for t in v.terms:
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
        for c in rule.antecedents:
            out.extend(self._ref_problems(c.variable, c.term, want_input=True))
        seen = set()
        for q in rule.consequents:
            out.extend(self._ref_problems(q.variable, q.term, want_input=False))
            if q.variable in seen:
                out.append(f"names output {q.variable!r} twice")
            seen.add(q.variable)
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
        for attr, allowed in (
            ("and_op", AND_OPS),
            ("or_op", OR_OPS),
            ("implication", IMPLICATIONS),
            ("aggregation", AGGREGATIONS),
            ("defuzzification", DEFUZZIFICATIONS),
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
        if s.semantics == "skfuzzy" and (s.implication != "min" or s.aggregation != "max"):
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

    def firing_on_grid(self, points_per_axis: int) -> tuple[list[np.ndarray], np.ndarray]:
        """Largest rule firing strength on a grid over the inputs: (axes, array)."""
        axes = [np.linspace(v.range[0], v.range[1], points_per_axis) for v in self.inputs]
        mesh = np.meshgrid(*axes, indexing="ij")
        values = {v.name: m for v, m in zip(self.inputs, mesh)}
        best = np.zeros(mesh[0].shape)
        for rule in self.rules:
            strengths = []
            for c in rule.antecedents:
                t = self.variable(c.variable).term(c.term)
                mu = evaluate_mf(t.shape, t.params, values[c.variable])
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
        return axes, best

    def coverage_gaps(self, points_per_axis: int | None = None) -> list[CoverageGap]:
        """Connected regions of a sample grid over the inputs where no rule fires."""
        if not self.inputs or self.errors():
            return []
        n = points_per_axis or max(5, min(61, round(4000 ** (1 / len(self.inputs)))))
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

    # -- edits ------------------------------------------------------------------------------

    def _edit(self, what: str, mutate) -> None:
        """Apply ``mutate()``; keep it only if it adds no validation error."""
        before = self.to_dict()
        old_errors = {i.message for i in self.errors()}
        try:
            mutate()
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            self._restore(before)
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
            raise EditRefused(f"{what}: {msg}") from None
        new = [i.message for i in self.errors() if i.message not in old_errors]
        if new:
            self._restore(before)
            raise EditRefused(f"{what} refused: {new[0]}")
        self.changed.emit(what)

    def _restore(self, data: dict) -> None:
        other = RuleSet.from_dict(data)
        for attr in ("name", "description", "inputs", "outputs", "rules", "settings", "binding"):
            setattr(self, attr, getattr(other, attr))

    def set_params(
        self, variable: str, term: str, params: list[float], shape: str | None = None
    ) -> None:
        """Give a term new parameters (and optionally a new shape)."""

        def mutate():
            t = self.variable(variable).term(term)
            if shape is not None:
                t.shape = shape
            t.params = [float(p) for p in params]

        self._edit(f"set {variable}.{term}", mutate)

    def move_vertex(self, variable: str, term: str, index: int, x: float) -> None:
        """Move parameter ``index`` of a term (a foot, a peak, a centre) to ``x``."""
        t = self.variable(variable).term(term)
        params = list(t.params)
        if not 0 <= index < len(params):
            raise EditRefused(f"{t.shape} {variable}.{term} has no parameter {index}")
        params[index] = float(x)
        self.set_params(variable, term, params)

    def add_term(self, variable: str, term: Term) -> None:
        def mutate():
            v = self.variable(variable)
            if term.name in v.term_names():
                raise ValueError(f"{variable} already has a term named {term.name!r}")
            v.terms.append(Term(term.name, term.shape, [float(p) for p in term.params]))

        self._edit(f"add term {variable}.{term.name}", mutate)

    def remove_term(self, variable: str, term: str) -> None:
        """Remove a term; refused while a rule uses it (the reason lists those rules)."""
        users = [
            i
            for i, r in enumerate(self.rules, start=1)
            if any(c.variable == variable and c.term == term for c in r.antecedents)
            or any(c.variable == variable and c.term == term for c in r.consequents)
        ]
        if users:
            raise EditRefused(
                f"remove {variable}.{term} refused: used by rule(s) "
                f"{', '.join(map(str, users))}; change or remove them first"
            )

        def mutate():
            v = self.variable(variable)
            v.terms.remove(v.term(term))

        self._edit(f"remove term {variable}.{term}", mutate)

    def rename_term(self, variable: str, old: str, new: str) -> None:
        """Rename a term and every rule clause that names it."""

        def mutate():
            v = self.variable(variable)
            if new in v.term_names():
                raise ValueError(f"{variable} already has a term named {new!r}")
            v.term(old).name = new
            for r in self.rules:
                for c in [*r.antecedents, *r.consequents]:
                    if c.variable == variable and c.term == old:
                        c.term = new

        self._edit(f"rename {variable}.{old}", mutate)

    def set_range(self, variable: str, lo: float, hi: float) -> None:
        def mutate():
            self.variable(variable).range = (float(lo), float(hi))

        self._edit(f"set range of {variable}", mutate)

    def add_rule(self, rule: Rule, index: int | None = None) -> None:
        def mutate():
            self.rules.insert(len(self.rules) if index is None else index, rule)

        self._edit("add rule", mutate)

    def replace_rule(self, index: int, rule: Rule) -> None:
        """Replace rule ``index`` (0-based)."""

        def mutate():
            self.rules[index] = rule

        self._edit(f"change rule {index + 1}", mutate)

    def remove_rule(self, index: int) -> None:
        def mutate():
            del self.rules[index]

        self._edit(f"remove rule {index + 1}", mutate)

    def set_gain(self, variable: str, gain: float) -> None:
        """Change the gain by which the controller scales an input (e.g. Fuzzy PD's kp, kd)."""

        def mutate():
            if self.binding is None or variable not in self.binding.inputs:
                raise ValueError(f"no binding for input {variable!r}")
            if not (isinstance(gain, (int, float)) and math.isfinite(gain) and gain > 0):
                raise ValueError(f"gain must be a positive number, got {gain!r}")
            self.binding.inputs[variable].gain = float(gain)

        self._edit(f"set gain of {variable}", mutate)

    def set_setting(self, name: str, value: Any) -> None:
        """Change one inference setting (``and_op``, ``defuzzification``, ...)."""

        def mutate():
            if not hasattr(self.settings, name):
                raise ValueError(f"no inference setting named {name!r}")
            setattr(self.settings, name, value)

        self._edit(f"set {name}", mutate)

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
                    "then": [{"variable": c.variable, "term": c.term} for c in r.consequents],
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
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RuleSetError(
                f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
            ) from None
        return cls.from_dict(data)

    @classmethod
    def load(cls, path: str | Path) -> RuleSet:
        path = Path(path)
        try:
            return cls.from_json(path.read_text(encoding="utf-8"))
        except RuleSetError as exc:
            raise RuleSetError(f"{path}: {exc}") from None

    @classmethod
    def from_dict(cls, data: Any) -> RuleSet:
        r = _Reader()
        data = r.obj(data, "rule set")
        version = data.get("schema_version")
        if version != SCHEMA_VERSION:
            raise RuleSetError(f"schema_version must be {SCHEMA_VERSION}, got {version!r}")
        s = r.obj(data.get("settings", {}), "settings")
        defaults = InferenceSettings()
        settings = InferenceSettings(**{k: s.get(k, getattr(defaults, k)) for k in vars(defaults)})
        unknown = set(s) - set(vars(defaults))
        if unknown:
            raise RuleSetError(f"settings: unknown key(s) {', '.join(sorted(unknown))}")
        binding = Binding.from_dict(data["binding"]) if "binding" in data else None
        rules = []
        for i, rd in enumerate(r.arr(data, "rules", "rule set")):
            where = f"rules[{i}]"
            rd = r.obj(rd, where)
            conn = rd.get("connective", "and")
            ants = [
                Clause(
                    r.text(c, "variable", f"{where}.if[{j}]"),
                    r.text(c, "term", f"{where}.if[{j}]"),
                    bool(c.get("not", False)),
                )
                for j, c in enumerate(r.objs(rd, "if", where))
            ]
            cons = [
                Consequent(
                    r.text(c, "variable", f"{where}.then[{j}]"),
                    r.text(c, "term", f"{where}.then[{j}]"),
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
            description=str(data.get("description", "")),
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
            raise RuleSetError(f"{where}: expected a number, got {value!r}")
        return float(value)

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
        return Variable(
            self.text(v, "name", where),
            (self.num(rng[0], f"{where}.range"), self.num(rng[1], f"{where}.range")),
            terms,
            str(v.get("unit", "")),
            None if default is None else self.num(default, f"{where}.default"),
        )
