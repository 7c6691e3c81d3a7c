"""Rule-set edits as command objects: ``apply(ruleset)``, ``inverse()``, ``description``.

Each edit is all-or-nothing: :meth:`Edit.apply` works on a copy of the rule set and, only when
the copy is no less valid than the original (no new validation error), takes the copy's
contents over; otherwise it raises :class:`~.model.EditRefused` with the reason and the rule
set is exactly as it was. After a successful apply, :meth:`Edit.inverse` is the edit that undoes
it (it remembers what it replaced), so an undo stack needs nothing but edits, and a station can
apply an edit and recompile its controller once.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

from stewart_gui.core.fuzzy.model import (
    Binding,
    Clause,
    Consequent,
    EditRefused,
    Rule,
    Term,
    name_problem,
)

if TYPE_CHECKING:
    from stewart_gui.core.fuzzy.model import RuleSet

#: exceptions a mutation of the copy may raise for a bad edit (turned into EditRefused)
_BAD_EDIT = (KeyError, IndexError, TypeError, ValueError, OverflowError, AttributeError)


class Edit:
    """One change of a rule set. Subclasses implement :meth:`_mutate` and :meth:`_undo`."""

    description: str = "edit"

    def __init__(self) -> None:
        self._applied = False

    def apply(self, ruleset: RuleSet) -> None:
        """Apply to ``ruleset`` in place, or raise :class:`EditRefused` leaving it unchanged."""
        old_errors = {i.message for i in ruleset.errors()}
        candidate = ruleset.copy()
        try:
            self._mutate(candidate)
        except EditRefused:
            raise
        except _BAD_EDIT as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
            raise EditRefused(f"{self.description}: {msg}") from None
        new = [i.message for i in candidate.errors() if i.message not in old_errors]
        if new:
            raise EditRefused(f"{self.description} refused: {new[0]}")
        ruleset.take_contents(candidate)
        self._applied = True
        ruleset.changed.emit(self.description)

    def inverse(self) -> Edit:
        """The edit undoing this one (available once it has been applied)."""
        if not self._applied:
            raise RuntimeError(f"{self.description!r} has not been applied: nothing to undo")
        return self._undo()

    def _mutate(self, rs: RuleSet) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _undo(self) -> Edit:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {self.description}>"


def _finite(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{what} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return float(value)


def _clauses(rule: Rule) -> list[Clause | Consequent]:
    return [*rule.antecedents, *rule.consequents]


def _canonical(rs: RuleSet, rule: Rule) -> Rule:
    """The rule as a .fis file holds it (so it round-trips exactly): clauses in input order,
    consequents in output order, a single clause joined by "and"."""
    rule = copy.deepcopy(rule)
    order_in = {v.name: i for i, v in enumerate(rs.inputs)}
    order_out = {v.name: i for i, v in enumerate(rs.outputs)}
    rule.antecedents.sort(key=lambda c: order_in.get(c.variable, len(order_in)))
    rule.consequents.sort(key=lambda c: order_out.get(c.variable, len(order_out)))
    if len(rule.antecedents) == 1:
        rule.connective = "and"
    return rule


class SetParams(Edit):
    """Give a term new parameters (and optionally a new shape)."""

    def __init__(
        self, variable: str, term: str, params: list[float], shape: str | None = None
    ) -> None:
        super().__init__()
        self.variable, self.term, self.shape = variable, term, shape
        self.params = list(params)
        self.description = f"set {variable}.{term}"
        self._old: tuple[list[float], str] | None = None

    def _mutate(self, rs: RuleSet) -> None:
        t = rs.variable(self.variable).term(self.term)
        params = [_finite(p, "a parameter") for p in self.params]
        self._old = (list(t.params), t.shape)
        if self.shape is not None:
            t.shape = self.shape
        t.params = params

    def _undo(self) -> Edit:
        assert self._old is not None
        params, shape = self._old
        undo = SetParams(self.variable, self.term, params, shape)
        undo.description = self.description
        return undo


class MoveVertex(SetParams):
    """Move parameter ``index`` of a term (a foot, a peak, a centre) to ``x``."""

    def __init__(self, variable: str, term: str, index: int, x: float) -> None:
        super().__init__(variable, term, [])
        self.index, self.x = index, x
        self.description = f"move {variable}.{term}"

    def _mutate(self, rs: RuleSet) -> None:
        t = rs.variable(self.variable).term(self.term)
        if not 0 <= self.index < len(t.params):
            raise ValueError(f"{t.shape} {self.variable}.{self.term} has no parameter {self.index}")
        self.params = list(t.params)
        self.params[self.index] = _finite(self.x, "the position")
        super()._mutate(rs)


class SetRange(Edit):
    def __init__(self, variable: str, lo: float, hi: float) -> None:
        super().__init__()
        self.variable, self.lo, self.hi = variable, lo, hi
        self.description = f"set range of {variable}"
        self._old: tuple[float, float] | None = None

    def _mutate(self, rs: RuleSet) -> None:
        v = rs.variable(self.variable)
        self._old = v.range
        v.range = (_finite(self.lo, "lo"), _finite(self.hi, "hi"))

    def _undo(self) -> Edit:
        assert self._old is not None
        return SetRange(self.variable, *self._old)


class AddTerm(Edit):
    def __init__(self, variable: str, term: Term, index: int | None = None) -> None:
        super().__init__()
        self.variable, self.term, self.index = variable, copy.deepcopy(term), index
        self.description = f"add term {variable}.{term.name}"

    def _mutate(self, rs: RuleSet) -> None:
        v = rs.variable(self.variable)
        why = name_problem(self.term.name)
        if why:
            raise ValueError(why)
        if self.term.name in v.term_names():
            raise ValueError(f"{self.variable} already has a term named {self.term.name!r}")
        t = Term(
            self.term.name, self.term.shape, [_finite(p, "a parameter") for p in self.term.params]
        )
        v.terms.insert(len(v.terms) if self.index is None else self.index, t)

    def _undo(self) -> Edit:
        return RemoveTerm(self.variable, self.term.name)


class RemoveTerm(Edit):
    """Remove a term; refused while a rule uses it (the reason lists those rules)."""

    def __init__(self, variable: str, term: str) -> None:
        super().__init__()
        self.variable, self.term = variable, term
        self.description = f"remove term {variable}.{term}"
        self._old: tuple[Term, int] | None = None

    def _mutate(self, rs: RuleSet) -> None:
        users = [
            i
            for i, r in enumerate(rs.rules, start=1)
            if any(c.variable == self.variable and c.term == self.term for c in _clauses(r))
        ]
        if users:
            raise EditRefused(
                f"remove {self.variable}.{self.term} refused: used by rule(s) "
                f"{', '.join(map(str, users))}; change or remove them first"
            )
        v = rs.variable(self.variable)
        t = v.term(self.term)
        self._old = (copy.deepcopy(t), v.terms.index(t))
        v.terms.remove(t)

    def _undo(self) -> Edit:
        assert self._old is not None
        return AddTerm(self.variable, *self._old)


class RenameTerm(Edit):
    """Rename a term and every rule clause that names it."""

    def __init__(self, variable: str, old: str, new: str) -> None:
        super().__init__()
        self.variable, self.old, self.new = variable, old, new
        self.description = f"rename {variable}.{old}"

    def _mutate(self, rs: RuleSet) -> None:
        v = rs.variable(self.variable)
        why = name_problem(self.new)
        if why:
            raise ValueError(why)
        if self.new in v.term_names():
            raise ValueError(f"{self.variable} already has a term named {self.new!r}")
        v.term(self.old).name = self.new
        for r in rs.rules:
            for c in _clauses(r):
                if c.variable == self.variable and c.term == self.old:
                    c.term = self.new

    def _undo(self) -> Edit:
        return RenameTerm(self.variable, self.new, self.old)


class AddRule(Edit):
    def __init__(self, rule: Rule, index: int | None = None) -> None:
        super().__init__()
        self.rule, self.index = copy.deepcopy(rule), index
        self.description = "add rule"
        self._at = 0

    def _mutate(self, rs: RuleSet) -> None:
        at = len(rs.rules) if self.index is None else self.index
        if not 0 <= at <= len(rs.rules):
            raise IndexError(f"no place {at + 1} for a rule ({len(rs.rules)} rules)")
        rs.rules.insert(at, _canonical(rs, self.rule))
        self._at = at

    def _undo(self) -> Edit:
        return RemoveRule(self._at)


class RemoveRule(Edit):
    def __init__(self, index: int) -> None:
        super().__init__()
        self.index = index
        self.description = f"remove rule {index + 1}"
        self._old: Rule | None = None

    def _mutate(self, rs: RuleSet) -> None:
        if not 0 <= self.index < len(rs.rules):
            raise IndexError(f"there is no rule {self.index + 1}")
        self._old = rs.rules.pop(self.index)

    def _undo(self) -> Edit:
        assert self._old is not None
        return AddRule(self._old, self.index)


class ReplaceRule(Edit):
    """Replace rule ``index`` (0-based)."""

    def __init__(self, index: int, rule: Rule) -> None:
        super().__init__()
        self.index, self.rule = index, copy.deepcopy(rule)
        self.description = f"change rule {index + 1}"
        self._old: Rule | None = None

    def _mutate(self, rs: RuleSet) -> None:
        if not 0 <= self.index < len(rs.rules):
            raise IndexError(f"there is no rule {self.index + 1}")
        self._old = rs.rules[self.index]
        rs.rules[self.index] = _canonical(rs, self.rule)

    def _undo(self) -> Edit:
        assert self._old is not None
        return ReplaceRule(self.index, self._old)


class SetRuleWeight(Edit):
    def __init__(self, index: int, weight: float) -> None:
        super().__init__()
        self.index, self.weight = index, weight
        self.description = f"weight of rule {index + 1}"
        self._old = 1.0

    def _mutate(self, rs: RuleSet) -> None:
        if not 0 <= self.index < len(rs.rules):
            raise IndexError(f"there is no rule {self.index + 1}")
        w = _finite(self.weight, "a rule weight")
        if not 0.0 <= w <= 1.0:
            raise ValueError(f"a rule weight must be in [0, 1], got {w:g}")
        self._old = rs.rules[self.index].weight
        rs.rules[self.index].weight = w

    def _undo(self) -> Edit:
        return SetRuleWeight(self.index, self._old)


class SetGain(Edit):
    """Change the gain by which the controller scales an input (e.g. Fuzzy PD's kp, kd)."""

    def __init__(self, variable: str, gain: float) -> None:
        super().__init__()
        self.variable, self.gain = variable, gain
        self.description = f"set gain of {variable}"
        self._old = 1.0

    def _mutate(self, rs: RuleSet) -> None:
        if rs.binding is None or self.variable not in rs.binding.inputs:
            raise ValueError(f"no binding for input {self.variable!r}")
        gain = _finite(self.gain, "a gain")
        if not gain > 0:
            raise ValueError(f"gain must be a positive number, got {self.gain!r}")
        self._old = rs.binding.inputs[self.variable].gain
        rs.binding.inputs[self.variable].gain = gain

    def _undo(self) -> Edit:
        return SetGain(self.variable, self._old)


class SetSetting(Edit):
    """Change one inference setting (``and_op``, ``defuzzification``, ...)."""

    def __init__(self, name: str, value: Any) -> None:
        super().__init__()
        self.name, self.value = name, value
        self.description = f"set {name}"
        self._old: Any = None

    def _mutate(self, rs: RuleSet) -> None:
        if self.name not in vars(rs.settings):
            raise ValueError(f"no inference setting named {self.name!r}")
        self._old = getattr(rs.settings, self.name)
        setattr(rs.settings, self.name, self.value)

    def _undo(self) -> Edit:
        return SetSetting(self.name, self._old)


class SetDefault(Edit):
    """Set the value an output takes when no rule fires (None: the middle of its range)."""

    def __init__(self, output: str, value: float | None) -> None:
        super().__init__()
        self.output, self.value = output, value
        self.description = f"set default of {output}"
        self._old: float | None = None

    def _mutate(self, rs: RuleSet) -> None:
        if rs.is_input(self.output):
            raise ValueError(f"{self.output!r} is an input: only outputs have a default")
        v = rs.variable(self.output)
        self._old = v.default
        v.default = None if self.value is None else _finite(self.value, "a default")

    def _undo(self) -> Edit:
        return SetDefault(self.output, self._old)


class SetBinding(Edit):
    """Replace the controller binding (None: the controller guesses one)."""

    def __init__(self, binding: Binding | None) -> None:
        super().__init__()
        self.binding = copy.deepcopy(binding)
        self.description = "set binding"
        self._old: Binding | None = None

    def _mutate(self, rs: RuleSet) -> None:
        self._old = rs.binding
        rs.binding = copy.deepcopy(self.binding)

    def _undo(self) -> Edit:
        return SetBinding(self._old)


__all__ = [
    "AddRule",
    "AddTerm",
    "Edit",
    "MoveVertex",
    "RemoveRule",
    "RemoveTerm",
    "RenameTerm",
    "ReplaceRule",
    "SetBinding",
    "SetDefault",
    "SetGain",
    "SetParams",
    "SetRange",
    "SetRuleWeight",
    "SetSetting",
]
