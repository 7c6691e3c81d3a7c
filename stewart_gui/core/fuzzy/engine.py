"""The compiled engine: a rule set turned into index arrays, evaluated without state.

Sugeno systems: each firing rule's activation (firing strength times weight) weights its
output function (constant, or linear in the clipped inputs); ``wtaver`` divides the weighted
sum by the activations' sum, ``wtsum`` does not (MATLAB's evalfis).

``compile_ruleset(ruleset)`` returns an :class:`Evaluator`. It reproduces scikit-fuzzy's
``ControlSystemSimulation.compute()`` (semantics "skfuzzy": each output set is sampled on the
output universe, refined where a term crosses its cut, and defuzzified by exact trapezoids)
or MATLAB's ``evalfis`` (semantics "matlab": sampled sets, discrete sums), with input
memberships computed exactly. Inputs are clipped to their ranges. When no rule fires, an
output takes its variable's ``default`` and is listed in :attr:`Inference.defaulted`.

An evaluator holds only read-only arrays built at compile time; every call allocates its own
working memory, so one evaluator (or several) may be used from many threads at once.
Only numpy is imported (scikit-fuzzy lives in :mod:`.skfuzzy_bridge`).
"""

from __future__ import annotations

import math
import threading
from bisect import bisect_left, bisect_right
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from stewart_gui.core.fuzzy.model import RuleSet
from stewart_gui.core.fuzzy.shapes import evaluate_mf, scalar_mf

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Inference:
    """Everything one inference computed, for the GUI's rule viewer.

    ``firing`` is each rule's antecedent strength and ``activation`` that times the rule's
    weight (rule order); ``memberships`` the fuzzified inputs; ``cuts`` each output term's
    accumulated activation (terms no rule names are absent); ``aggregated`` each output's
    aggregated set as (x, membership) arrays; ``defaulted`` the outputs for which no rule
    fired (their value is the variable's default).
    """

    outputs: dict[str, float]
    defaulted: tuple[str, ...]
    firing: np.ndarray
    activation: np.ndarray
    memberships: dict[str, dict[str, float]]
    cuts: dict[str, dict[str, float]]
    aggregated: dict[str, tuple[np.ndarray, np.ndarray]]
    #: Sugeno: each output's value of every rule's output function (NaN where a rule does
    #: not name that output); empty for Mamdani
    rule_outputs: dict[str, np.ndarray] = field(default_factory=dict)


def _universe(lo: float, hi: float, n: int, semantics: str) -> np.ndarray:
    """The output samples: numpy's linspace (skfuzzy's universes) or MATLAB's, which rounds
    differently (``lo + (k * (hi - lo)) / (n - 1)``; ties in mom/som/lom depend on it)."""
    if semantics != "matlab":
        return np.linspace(lo, hi, n)
    u = lo + (np.arange(n) * (hi - lo)) / (n - 1)
    u[-1] = hi
    return u


def _rule_tables(ruleset: RuleSet, output: str, term_names: list[str]):
    """Which rules feed which term of ``output``: (term row, rule index) pairs as two arrays,
    and a padded matrix of rule indices per term row (padding: the index of a 0.0 appended
    to the activations)."""
    pairs = [
        (term_names.index(c.label), r)
        for r, rule in enumerate(ruleset.rules)
        for c in rule.consequents
        if c.variable == output
    ]
    rows = np.array([p[0] for p in pairs], dtype=np.intp)
    rules = np.array([p[1] for p in pairs], dtype=np.intp)
    width = max([1, *(sum(1 for p in pairs if p[0] == k) for k in range(len(term_names)))])
    table = np.full((len(term_names), width), len(ruleset.rules), dtype=np.intp)
    for k in range(len(term_names)):
        rules_k = [p[1] for p in pairs if p[0] == k]
        table[k, : len(rules_k)] = rules_k
    return rows, rules, table


class _SugenoOutput:
    """Compiled data for one Sugeno output: its terms' output functions as coefficients."""

    def __init__(self, ruleset: RuleSet, index: int) -> None:
        var = ruleset.outputs[index]
        self.name = var.name
        self.default = var.default_value
        self.span = var.range[1] - var.range[0]
        self.term_names = var.term_names()
        n_in = len(ruleset.inputs)
        #: per term: the input coefficients (None for a constant) and the constant
        self.coefs: list[list[float] | None] = []
        self.consts: list[float] = []
        for t in var.terms:
            p = [float(v) for v in t.params]
            self.coefs.append(p[:n_in] if t.shape == "linear" else None)
            self.consts.append(p[-1])
        self.all_constant = all(c is None for c in self.coefs)
        self.pair_rows, self.pair_rules, self.term_rules = _rule_tables(
            ruleset, var.name, self.term_names
        )

    def values(self, x: list[float]) -> list[float]:
        """Every term's output function at the (clipped) inputs ``x``."""
        if self.all_constant:
            return self.consts
        return [
            c if a is None else c + sum(ai * xi for ai, xi in zip(a, x))
            for a, c in zip(self.coefs, self.consts)
        ]


class _Output:
    """Compiled data for one output variable."""

    def __init__(self, ruleset: RuleSet, index: int) -> None:
        var = ruleset.outputs[index]
        s = ruleset.settings
        self.name = var.name
        self.default = var.default_value
        named = {
            (c.term, c.negated)
            for r in ruleset.rules
            for c in r.consequents
            if c.variable == var.name
        }
        # the output sets the rules name (skfuzzy skips unnamed terms): terms, then complements
        sets = [(t, neg) for neg in (False, True) for t in var.terms if (t.name, neg) in named]
        self.term_names = [f"not {t.name}" if neg else t.name for t, neg in sets]
        self.universe = _universe(var.range[0], var.range[1], s.output_samples, s.semantics)
        rows = []
        for t, neg in sets:
            mu = evaluate_mf(t.shape, t.params, self.universe)
            rows.append(1.0 - mu if neg else mu)
        self.mf = np.array(rows).reshape(len(sets), len(self.universe))
        self.du = np.diff(self.universe)
        self.pair_rows, self.pair_rules, self.term_rules = _rule_tables(
            ruleset, var.name, self.term_names
        )
        self._prepare_fast_centroid()

    def _prepare_fast_centroid(self) -> None:
        """Python lists for :meth:`fast_centroid`; ``unimodal`` False disables it."""
        u, du = self.universe, self.du
        # weights turning the grid samples into the trapezoid rule's area and first moment
        w_area, w_moment = np.zeros_like(u), np.zeros_like(u)
        w_area[:-1] += du / 2.0
        w_area[1:] += du / 2.0
        w_moment[:-1] += du * (2.0 * u[:-1] + u[1:]) / 6.0
        w_moment[1:] += du * (u[:-1] + 2.0 * u[1:]) / 6.0
        self.weights = np.array([w_area, w_moment])
        self.u_list, self.du_list = u.tolist(), du.tolist()
        self.mf_list = self.mf.tolist()
        self.mf_rows = list(self.mf)  # row views: indexing a list beats indexing the 2-D array
        self.peak, self.rise, self.fall = [], [], []
        self.unimodal = True
        for row in self.mf:
            p = int(np.argmax(row))
            rise, fall = row[: p + 1], -row[p:]
            self.unimodal &= bool(np.all(np.diff(rise) >= 0) and np.all(np.diff(fall) >= 0))
            self.peak.append(p)
            self.rise.append(rise.tolist())
            self.fall.append(fall.tolist())
        self._prepare_chained()

    def _prepare_chained(self) -> None:
        """Prefix sums for :meth:`_chained_sums`, when the terms form a chain.

        A chain: each term is non-zero on one run of samples, the runs are in term order,
        only neighbours overlap, and where they do the left one falls and the right one
        rises. Then the aggregated set is, from left to right, one clipped term after the
        other, and its trapezoid sums are differences of per-term prefix sums.
        """
        self.chained = False
        if not self.unimodal or not len(self.mf):
            return
        nonzero = [np.flatnonzero(row > 0.0) for row in self.mf]
        if any(len(nz) == 0 for nz in nonzero):
            return
        lo = [int(nz[0]) for nz in nonzero]
        hi = [int(nz[-1]) for nz in nonzero]
        if any(hi[k] - lo[k] + 1 != len(nonzero[k]) for k in range(len(lo))):
            return
        last_peak = [int(len(row) - 1 - np.argmax(row[::-1])) for row in self.mf]
        for k in range(len(lo) - 1):
            if lo[k + 1] < lo[k] or hi[k + 1] < hi[k]:
                return
            if k + 2 < len(lo) and hi[k] >= lo[k + 2]:
                return
            if lo[k + 1] <= hi[k] and not (lo[k + 1] >= self.peak[k] and hi[k] <= last_peak[k + 1]):
                return
        zero = np.zeros((2, 1))
        self.lo, self.hi = lo, hi
        self.prefix = np.hstack([zero, np.cumsum(self.weights, axis=1)]).tolist()
        self.term_prefix = [
            np.hstack([zero, np.cumsum(self.weights * row, axis=1)]).tolist() for row in self.mf
        ]
        self.chained = True

    def _chained_sums(
        self, rows: list[int], cut: list[float], plateaus: list[tuple[int, int] | None]
    ) -> tuple[float, float]:
        """The trapezoid area and moment of the aggregated set on the output samples (as
        ``weights @ y``), for a chain of terms (:meth:`_prepare_chained`). ``plateaus``:
        per row, the first and last sample where the term reaches its cut (None: nowhere)."""
        (pa, pm), lo, hi, mfl = self.prefix, self.lo, self.hi, self.mf_list
        area = moment = 0.0
        start = lo[rows[0]]
        for n, k in enumerate(rows):
            c = cut[k]
            end = hi[k]
            if n + 1 < len(rows) and rows[n + 1] == k + 1 and lo[k + 1] <= end:
                # overlap with the next term: it takes over at the first sample where it is
                # higher (bisection: on the overlap this one falls and that one rises)
                m_a, m_b, c_b = mfl[k], mfl[k + 1], cut[k + 1]
                a, b = lo[k + 1], end + 1
                va, vb = m_a[a], m_b[a]
                if (vb if vb < c_b else c_b) > (va if va < c else c):
                    b = a  # most often it is higher from its first sample on
                while a < b:
                    mid = (a + b) // 2
                    va, vb = m_a[mid], m_b[mid]
                    if (vb if vb < c_b else c_b) > (va if va < c else c):
                        b = mid
                    else:
                        a = mid + 1
                switch = a
                end = switch - 1
            else:
                switch = None
            if end >= start:
                ta, tm = self.term_prefix[k]
                area += ta[end + 1] - ta[start]
                moment += tm[end + 1] - tm[start]
                # where the term is at or above its cut, the set is the cut, not the term
                plateau = plateaus[n]
                if plateau is not None:
                    a, b = plateau
                    if a < start:
                        a = start
                    if b > end:
                        b = end
                    if a <= b:
                        area += c * (pa[b + 1] - pa[a]) - (ta[b + 1] - ta[a])
                        moment += c * (pm[b + 1] - pm[a]) - (tm[b + 1] - tm[a])
            if n + 1 < len(rows):
                start = switch if switch is not None else lo[rows[n + 1]]
        return area, moment

    def fast_centroid(self, cut: list[float]) -> float | None:
        """skfuzzy's centroid for these term cuts, without building the refined universe.

        The trapezoid rule over the output samples (prefix sums for a chain of terms, else
        one matrix product) plus, for each point
        where a term crosses its cut (found by bisection on the term's rising and falling
        samples), the triangle that point adds above the chord it splits. skfuzzy also adds
        the points where terms cut at zero leave zero; they lie on straight pieces of the
        set unless two terms cross between the same two samples, and are left out (the
        equivalence tests bound the difference).
        """
        rows = [k for k, c in enumerate(cut) if c > 0.0]
        if not rows:
            return None
        mfl, last = self.mf_list, len(self.u_list) - 1
        rise, fall, peak = self.rise, self.fall, self.peak
        crossings = []
        plateaus: list[tuple[int, int] | None] = []  # samples where each term reaches its cut
        for k in rows:
            c, m, p = cut[k], mfl[k], peak[k]
            first = bisect_left(rise[k], c)
            if first > p:
                plateaus.append(None)
                continue  # the term's samples never reach its cut
            if first > 0:
                i = first - 1
                crossings.append((i, (c - m[i]) / (m[i + 1] - m[i])))
            end = p + bisect_right(fall[k], -c) - 1
            if end < last:
                crossings.append((end, (c - m[end]) / (m[end + 1] - m[end])))
            plateaus.append((first, end))
        if self.chained:
            area, moment = self._chained_sums(rows, cut, plateaus)
        else:
            mf = self.mf_rows
            k0 = rows[0]
            y = np.minimum(mf[k0], cut[k0])
            if len(rows) > 1:  # row by row: numpy's axis reductions are slow on small arrays
                tmp = np.empty_like(y)
                for k in rows[1:]:
                    np.maximum(y, np.minimum(mf[k], cut[k], out=tmp), out=y)
            area, moment = np.dot(self.weights, y).tolist()
        if not crossings:
            return moment / area if area > 0.0 else None
        crossings.sort()
        u, du = self.u_list, self.du_list
        pairs = [(mfl[k], cut[k]) for k in rows]
        prev_i = -1
        x_a = y_a = x_b = y_b = 0.0
        for i, t in crossings:
            j = i + 1
            y_p = 0.0  # the set's height at the crossing: the largest clipped term there
            if i != prev_i:  # first point inserted in this interval: splits the grid chord
                y_a = y_b = 0.0  # and the set at both ends of the interval, in the same pass
                for m, c in pairs:
                    v, w = m[i], m[j]
                    h = v + (w - v) * t
                    if h > c:
                        h = c
                    if h > y_p:
                        y_p = h
                    if v > c:
                        v = c
                    if v > y_a:
                        y_a = v
                    if w > c:
                        w = c
                    if w > y_b:
                        y_b = w
                x_a, x_b = u[i], u[j]
            else:
                for m, c in pairs:
                    v = m[i]
                    v += (m[j] - v) * t
                    if v > c:
                        v = c
                    if v > y_p:
                        y_p = v
            x_p = u[i] + t * du[i]
            d_area = 0.5 * ((x_b - x_a) * (y_p - y_a) - (y_b - y_a) * (x_p - x_a))
            area += d_area
            moment += d_area * (x_a + x_p + x_b) / 3.0
            x_a, y_a, prev_i = x_p, y_p, i  # the next point in this interval splits (p, b)
        return moment / area if area > _EPS else moment / _EPS


class Evaluator:
    """A compiled rule set. Build with :func:`compile_ruleset`."""

    #: evaluators built so far (:func:`compile_count`)
    built = 0

    def __init__(self, ruleset: RuleSet) -> None:
        errors = ruleset.errors()
        if errors:
            raise ValueError(f"rule set {ruleset.name!r} is not valid: {errors[0].message}")
        Evaluator.built += 1
        s = ruleset.settings
        self.name = ruleset.name
        self.semantics = s.semantics
        self.settings = replace(s)  # a copy: later edits of the rule set do not reach us
        self.input_names = [v.name for v in ruleset.inputs]
        self.output_names = [v.name for v in ruleset.outputs]
        self.rule_count = len(ruleset.rules)
        self._ranges = [v.range for v in ruleset.inputs]
        self._term_names = [v.term_names() for v in ruleset.inputs]
        self._mfs = [[scalar_mf(t.shape, t.params) for t in v.terms] for v in ruleset.inputs]
        offsets, n = {}, 0
        for v in ruleset.inputs:
            for t in v.terms:
                offsets[(v.name, t.name)] = n
                n += 1
        self._n_terms = n
        one, zero = 2 * n, 2 * n + 1  # slots holding 1.0 (AND padding) and 0.0 (OR padding)
        width = max(len(r.antecedents) for r in ruleset.rules)
        and_rows, or_rows, and_pos, or_pos = [], [], [], []
        for i, r in enumerate(ruleset.rules):
            slots = [offsets[(c.variable, c.term)] + (n if c.negated else 0) for c in r.antecedents]
            if r.connective == "or" and len(slots) > 1:
                or_rows.append(slots + [zero] * (width - len(slots)))
                or_pos.append(i)
            else:
                and_rows.append(slots + [one] * (width - len(slots)))
                and_pos.append(i)
        self._and_idx = np.array(and_rows, dtype=np.intp).reshape(len(and_rows), width)
        self._or_idx = np.array(or_rows, dtype=np.intp).reshape(len(or_rows), width)
        self._and_pos = np.array(and_pos, dtype=np.intp)
        self._or_pos = np.array(or_pos, dtype=np.intp)
        self._all_and = not or_pos
        self._weights = np.array([r.weight for r in ruleset.rules], dtype=float)
        self.sugeno = s.kind == "sugeno"
        self._wtsum = s.defuzzification == "wtsum"
        self._outputs: list = [
            (_SugenoOutput if self.sugeno else _Output)(ruleset, i)
            for i in range(len(ruleset.outputs))
        ]
        self._compile_python_rules(ruleset, offsets)
        self._sugeno_direct = (
            self.sugeno
            and len(self._outputs) == 1
            and not self._negations
            and not self._always_rules
        )
        self._pair_table = (
            self._compile_pair_table(ruleset, offsets) if self._sugeno_direct else None
        )
        self._fast = not self.sugeno and (
            s.semantics == "skfuzzy"
            and s.defuzzification == "centroid"
            and all(o.unimodal for o in self._outputs)
        )
        self._output_spans = {v.name: float(v.range[1] - v.range[0]) for v in ruleset.outputs}

    def _compile_python_rules(self, ruleset: RuleSet, offsets: dict) -> None:
        """Rules as tuples for the scalar path, where plain Python beats numpy's call cost.

        An AND rule (or a single antecedent) is filed under one of its plain (not negated)
        antecedent slots: it can only fire when that membership is above zero, and only a
        few are (so only a few rules are looked at). Other rules are always evaluated.
        """
        n = self._n_terms
        self._negations = any(c.negated for r in ruleset.rules for c in r.antecedents)
        rows = {
            (o.name, t): (j, o.term_names.index(t))
            for j, o in enumerate(self._outputs)
            for t in o.term_names
        }
        self._rules_by_slot: list[list[tuple]] = [[] for _ in range(n)]
        self._always_rules: list[tuple] = []
        for r in ruleset.rules:
            slots = tuple(
                offsets[(c.variable, c.term)] + (n if c.negated else 0) for c in r.antecedents
            )
            is_or = r.connective == "or" and len(slots) > 1
            # 0: one antecedent; 1 and 3: two joined by AND as min or as product; 2: any other
            pair_and = len(slots) == 2 and not is_or
            kind = (
                0
                if len(slots) == 1
                else (1 if self.settings.and_op == "min" else 3)
                if pair_and
                else 2
            )
            cons = tuple(rows[(c.variable, c.label)] for c in r.consequents)
            rule = (kind, slots[0], slots[-1], slots, is_or, r.weight, cons)
            plain = [j for j in slots if j < n]
            if is_or or not plain:
                self._always_rules.append(rule)
            else:
                self._rules_by_slot[plain[0]].append(rule)

    def _compile_pair_table(self, ruleset: RuleSet, offsets: dict) -> list[dict] | None:
        """For a two-input system whose every rule ANDs one term of each input: per term of
        the first input, {term slot of the second: [(weight, output term row)]}, so that only
        the rules whose two memberships are both above zero are visited. None otherwise."""
        if len(ruleset.inputs) != 2:
            return None
        first = [offsets[(ruleset.inputs[0].name, t)] for t in ruleset.inputs[0].term_names()]
        table: list[dict] = [{} for _ in first]
        row = {t: k for k, t in enumerate(self._outputs[0].term_names)}
        a, b = ruleset.inputs[0].name, ruleset.inputs[1].name
        for r in ruleset.rules:
            names = [c.variable for c in r.antecedents]
            if len(r.antecedents) != 2 or sorted(names) != sorted([a, b]) or a == b:
                return None
            ca, cb = sorted(r.antecedents, key=lambda c: c.variable != a)
            hits = table[offsets[(a, ca.term)]].setdefault(offsets[(b, cb.term)], [])
            hits.extend((r.weight, row[c.label]) for c in r.consequents)
        self._split = len(first)
        return table

    def _cuts(self, mu: list[float]) -> list[list[float]]:
        """Each output term's accumulated activation (max over the rules naming it)."""
        cuts = [[0.0] * len(o.term_names) for o in self._outputs]
        for f, cons in self._fired(mu):
            for j, k in cons:
                c = cuts[j]
                if f > c[k]:
                    c[k] = f
        return cuts

    def _sugeno(self, values: list[float]) -> tuple[list[float], bool]:
        """Sugeno outputs (output order) for clipped input values, and whether some output
        took its default (no rule naming it fired)."""
        outs = self._outputs
        num = [0.0] * len(outs)
        den = [0.0] * len(outs)
        zs = [o.values(values) for o in outs]
        mu = self._memberships(values)
        if self._pair_table is not None:  # two inputs, one term of each per rule
            z, n0, d0 = zs[0], 0.0, 0.0
            split, table = self._split, self._pair_table
            use_min = self.settings.and_op == "min"
            second = [(j, m) for j, m in enumerate(mu[split:], split) if m > 0.0]
            for i, m_a in enumerate(mu[:split]):
                if m_a > 0.0:
                    hits_a = table[i]
                    for j, m_b in second:
                        hits = hits_a.get(j)
                        if hits is not None:
                            f = (m_a if m_a < m_b else m_b) if use_min else m_a * m_b
                            for weight, k in hits:
                                a = f * weight
                                n0 += a * z[k]
                                d0 += a
            num[0], den[0] = n0, d0
        elif self._sugeno_direct:  # one output, plain AND rules: accumulate as they fire
            z, n0, d0 = zs[0], 0.0, 0.0
            by_slot = self._rules_by_slot
            for j, m in enumerate(mu):
                if m > 0.0:
                    for kind, s0, s1, slots, _, weight, cons in by_slot[j]:
                        if kind == 3:
                            f = mu[s0] * mu[s1]
                        elif kind == 1:
                            f, b = mu[s0], mu[s1]
                            if b < f:
                                f = b
                        elif kind == 0:
                            f = mu[s0]
                        else:
                            f = self._strength(slots, False, mu)
                        if f > 0.0:
                            f *= weight
                            for _, k in cons:
                                n0 += f * z[k]
                                d0 += f
            num[0], den[0] = n0, d0
        else:
            for f, cons in self._fired(mu):
                for j, k in cons:
                    num[j] += f * zs[j][k]
                    den[j] += f
        result, defaulted = [], False
        for o, n, d in zip(outs, num, den):
            if d > 0.0:
                result.append(n if self._wtsum else n / d)
            else:
                result.append(o.default)
                defaulted = True
        return result, defaulted

    def _strength(self, slots: tuple, is_or: bool, ext: list[float]) -> float:
        """A rule's firing strength from its antecedent slots (any number, AND or OR)."""
        s = self.settings
        vals = [ext[j] for j in slots]
        if is_or:
            return max(vals) if s.or_op == "max" else 1.0 - math.prod(1.0 - v for v in vals)
        return min(vals) if s.and_op == "min" else math.prod(vals)

    def _fired(self, mu: list[float]) -> list[tuple[float, tuple]]:
        """(activation, consequents) of every rule that fires for the memberships ``mu``."""
        ext = mu + [1.0 - m for m in mu] if self._negations else mu
        by_slot = self._rules_by_slot
        candidates = [rule for j, m in enumerate(mu) if m > 0.0 for rule in by_slot[j]]
        if self._always_rules:
            candidates += self._always_rules
        fired = []
        for kind, s0, s1, slots, is_or, weight, cons in candidates:
            if kind == 1:
                f, b = ext[s0], ext[s1]
                if b < f:
                    f = b
            elif kind == 0:
                f = ext[s0]
            elif kind == 3:
                f = ext[s0] * ext[s1]
            else:
                f = self._strength(slots, is_or, ext)
            if f > 0.0:
                fired.append((f * weight, cons))
        return fired

    # -- public -----------------------------------------------------------------------------

    def evaluate(
        self, inputs: Mapping[str, float], *, defaulted: list[str] | None = None
    ) -> dict[str, float]:
        """Crisp outputs for crisp inputs ({name: value}); clipped to the input ranges.

        Outputs for which no rule fired take their default; pass a list as ``defaulted``
        to have their names appended to it.
        """
        values = self._values(inputs)
        if self.sugeno:
            result, fell_back = self._sugeno(values)
            if fell_back and defaulted is not None:
                defaulted.extend(
                    o.name for o, v in zip(self._outputs, self._sugeno_defaulted(values)) if v
                )
            return dict(zip(self.output_names, result))
        if self._fast:
            out = {}
            for o, cut in zip(self._outputs, self._cuts(self._memberships(values))):
                v = o.fast_centroid(cut)
                out[o.name] = o.default if v is None else v
                if v is None and defaulted is not None:
                    defaulted.append(o.name)
            return out
        return self._evaluate_slow(values, defaulted)

    def _evaluate_values(self, raw: list[float]) -> tuple[list[float], bool]:
        """:meth:`evaluate` without the dicts, for the controllers: input values in input
        order to (outputs in output order, whether some output took its default)."""
        values = []
        for v, (lo, hi) in zip(raw, self._ranges):
            if v - v != 0.0:  # NaN or infinite
                raise ValueError(f"inputs must be finite numbers, got {raw}")
            values.append(lo if v < lo else hi if v > hi else v)
        if self.sugeno:
            return self._sugeno(values)
        if not self._fast:
            fell_back: list[str] = []
            out = self._evaluate_slow(values, fell_back)
            return [out[n] for n in self.output_names], bool(fell_back)
        result, defaulted = [], False
        for o, cut in zip(self._outputs, self._cuts(self._memberships(values))):
            v = o.fast_centroid(cut)
            if v is None:
                v, defaulted = o.default, True
            result.append(v)
        return result, defaulted

    def _evaluate_slow(self, values: list[float], defaulted: list[str] | None) -> dict:
        """:meth:`evaluate` through the full aggregated sets (other semantics and methods)."""
        out = {}
        mu = self._memberships(values)
        act = self._activation(mu)[1]
        for o in self._outputs:
            value, _, _, _, fell_back = self._defuzz(o, act)
            out[o.name] = value
            if fell_back and defaulted is not None:
                defaulted.append(o.name)
        return out

    def _sugeno_defaulted(self, values: list[float]) -> list[bool]:
        """Per output: whether no rule naming it fired."""
        act = self._activation(self._memberships(values))[1]
        return [not (act[o.pair_rules] > 0.0).any() for o in self._outputs]

    def infer(self, inputs: Mapping[str, float]) -> Inference:
        """One inference with its intermediate results (firing strengths, sets, defaults).

        For a Sugeno output, ``aggregated`` holds each rule's output-function value (x) and
        activation (y), sorted by x: the impulses whose weighted average (or sum) it is.
        """
        values = self._values(inputs)
        mu = self._memberships(values)
        firing, act = self._activation(mu)
        outputs, cuts, aggregated, defaulted = {}, {}, {}, []
        rule_outputs: dict[str, np.ndarray] = {}
        if self.sugeno:
            result, _ = self._sugeno(values)
            for o, value, fell_back in zip(self._outputs, result, self._sugeno_defaulted(values)):
                outputs[o.name] = value
                z = np.array(o.values(values))[o.pair_rows]
                w = act[o.pair_rules]
                per_rule = np.full(self.rule_count, np.nan)
                per_rule[o.pair_rules] = z
                rule_outputs[o.name] = per_rule
                order = np.argsort(z, kind="stable")
                aggregated[o.name] = (z[order], w[order])
                cuts[o.name] = dict(zip(o.term_names, act[o.term_rules].max(axis=1).tolist()))
                if fell_back:
                    defaulted.append(o.name)
        for o in self._outputs if not self.sugeno else ():
            value, x, y, cut, fell_back = self._defuzz(o, act)
            outputs[o.name] = value
            aggregated[o.name] = (x, y)
            cuts[o.name] = dict(zip(o.term_names, cut.tolist()))
            if fell_back:
                defaulted.append(o.name)
        memberships, k = {}, 0
        for name, terms in zip(self.input_names, self._term_names):
            memberships[name] = dict(zip(terms, mu[k : k + len(terms)]))
            k += len(terms)
        return Inference(
            outputs,
            tuple(defaulted),
            firing,
            act[:-1],
            memberships,
            cuts,
            aggregated,
            rule_outputs,
        )

    def evaluate_many(self, inputs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """:meth:`evaluate` over arrays (broadcast together), e.g. for a control surface."""
        arrays = np.broadcast_arrays(
            *[np.asarray(self._get(inputs, n), dtype=float) for n in self.input_names]
        )
        shape = arrays[0].shape
        flat = [a.ravel() for a in arrays]
        out = {n: np.empty(flat[0].size) for n in self.output_names}
        names = self.input_names
        for j in range(flat[0].size):
            result = self.evaluate({n: float(a[j]) for n, a in zip(names, flat)})
            for name, v in result.items():
                out[name][j] = v
        return {n: v.reshape(shape) for n, v in out.items()}

    def output_span(self, name: str) -> float:
        return float(self._output_spans[name])

    def lookup_table(self, points_per_axis: int | None = None) -> LookupTable:
        """A precomputed, interpolated surface of this evaluator (see :class:`LookupTable`)."""
        return LookupTable(self, points_per_axis)

    # -- internals --------------------------------------------------------------------------

    @staticmethod
    def _get(inputs: Mapping, name: str):
        try:
            return inputs[name]
        except KeyError:
            raise ValueError(f"missing input {name!r}") from None

    def _values(self, inputs: Mapping[str, float]) -> list[float]:
        values = []
        for name, (lo, hi) in zip(self.input_names, self._ranges):
            v = float(self._get(inputs, name))
            if not math.isfinite(v):
                raise ValueError(f"input {name!r} is not a finite number: {v}")
            values.append(lo if v < lo else hi if v > hi else v)
        return values

    def _memberships(self, values: list[float]) -> list[float]:
        return [f(v) for v, fs in zip(values, self._mfs) for f in fs]

    def _activation(self, mu: list[float]) -> tuple[np.ndarray, np.ndarray]:
        """Antecedent strengths and activations (with a trailing 0.0 for padding)."""
        ext = np.array(mu + [1.0 - m for m in mu] + [1.0, 0.0])
        s = self.settings
        and_vals = ext[self._and_idx]
        f_and = and_vals.min(axis=1) if s.and_op == "min" else and_vals.prod(axis=1)
        if self._all_and:
            firing = f_and
        else:
            or_vals = ext[self._or_idx]
            f_or = or_vals.max(axis=1) if s.or_op == "max" else 1.0 - (1.0 - or_vals).prod(axis=1)
            firing = np.empty(self.rule_count)
            firing[self._and_pos] = f_and
            firing[self._or_pos] = f_or
        act = np.empty(self.rule_count + 1)
        np.multiply(firing, self._weights, out=act[:-1])
        act[-1] = 0.0
        return firing, act

    def _defuzz(self, o: _Output, act: np.ndarray):
        """(value, x, aggregated membership, term cuts, defaulted) for one output."""
        if not o.term_names:
            return o.default, o.universe, np.zeros_like(o.universe), np.zeros(0), True
        cut = act[o.term_rules].max(axis=1)
        if self.semantics == "skfuzzy":
            x, y = _skfuzzy_set(o, cut)
            value = _skfuzzy_defuzz(x, y, self.settings.defuzzification)
        else:
            x = o.universe
            y = _matlab_set(o, cut, act, self.settings)
            value = _matlab_defuzz(x, y, self.settings.defuzzification)
        if value is None:
            return o.default, x, y, cut, True
        return value, x, y, cut, False


_COMPILED: OrderedDict[str, Evaluator] = OrderedDict()
_COMPILED_KEEP = 8
_COMPILED_LOCK = threading.Lock()


def compile_ruleset(ruleset: RuleSet) -> Evaluator:
    """Compile a valid rule set into a stateless, thread-safe :class:`Evaluator`.

    The last few evaluators are kept by the rule set's content: an evaluator never changes,
    so the controller swapped in after an edit and the editor's views of that edit share
    one compile.
    """
    key = ruleset.to_json()
    with _COMPILED_LOCK:
        found = _COMPILED.get(key)
        if found is not None:
            _COMPILED.move_to_end(key)
            return found
    ev = Evaluator(ruleset)
    with _COMPILED_LOCK:
        _COMPILED[key] = ev
        while len(_COMPILED) > _COMPILED_KEEP:
            _COMPILED.popitem(last=False)
    return ev


def compile_count() -> int:
    """How many evaluators have been built (not found in the cache) so far."""
    return Evaluator.built


# -- scikit-fuzzy semantics -----------------------------------------------------------------


def _skfuzzy_set(o: _Output, cut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The aggregated set as skfuzzy's ``CrispValueCalculator.find_memberships`` builds it,
    step for step (the max-based defuzzifications depend on its exact rounding).

    The universe gains the points where each named term crosses its cut (for a cut of 0:
    where it leaves zero); the set is the max of the clipped, interpolated terms.
    """
    u = o.universe
    if not (cut > 0.0).any():
        return u, np.zeros_like(u)
    new = []
    for m, c in zip(o.mf, cut):
        idx = np.nonzero(np.diff(m > c if c == 0.0 else m >= c))[0]
        new.append(u[idx] + (c - m[idx]) * (u[idx + 1] - u[idx]) / (m[idx + 1] - m[idx]))
    x = np.union1d(u, np.concatenate(new))
    y = np.zeros_like(x)
    for m, c in zip(o.mf, cut):
        if c > 0.0:
            np.maximum(y, np.minimum(c, np.interp(x, u, m)), out=y)
    return x, y


def _skfuzzy_defuzz(x: np.ndarray, y: np.ndarray, method: str) -> float | None:
    if not y.sum() > 0.0:
        return None
    if method == "centroid":  # exact trapezoids: area dx (y1 + y2) / 2, moment below / 6
        dx, ys, xy = np.diff(x), y[1:] + y[:-1], x * y
        moment6 = (dx * (x[1:] + x[:-1])) @ ys + dx @ (xy[1:] + xy[:-1])
        return float(moment6 / 6.0 / max(0.5 * (dx @ ys), _EPS))
    if method == "bisector":
        x1, dx, y1, y2 = x[:-1], np.diff(x), y[:-1], y[1:]
        return _bisector(x1, dx, y1, y2, 0.5 * dx * (y1 + y2))
    peak = y == y.max()
    if method == "mom":
        return float(np.mean(x[peak]))
    return float(np.min(x[peak]) if method == "som" else np.max(x[peak]))


def _bisector(x1, dx, y1, y2, area) -> float:
    """skfuzzy's bisector: where the cumulative trapezoid area reaches half the total."""
    cum = np.cumsum(area)
    half = cum[-1] / 2.0
    j = int(np.nonzero(cum >= half)[0][0])
    sub = half - (cum[j - 1] if j > 0 else 0.0)
    a, b, w = float(y1[j]), float(y2[j]), float(dx[j])
    if a == b:
        return float(x1[j] + sub / a)
    if a == 0.0:
        return float(x1[j] + math.sqrt(2.0 * sub * w / b))
    if b == 0.0:
        return float(x1[j] + w - math.sqrt(w * w - 2.0 * sub * w / a))
    m = (b - a) / w
    return float(x1[j] - (a - math.sqrt(a * a + 2.0 * m * sub)) / m)


# -- MATLAB semantics -----------------------------------------------------------------------


def _matlab_set(o: _Output, cut: np.ndarray, act: np.ndarray, s) -> np.ndarray:
    """evalfis' aggregated set on the output samples."""
    if s.aggregation == "max":  # max over rules commutes with the implication: use term cuts
        implied = np.minimum(cut[:, None], o.mf) if s.implication == "min" else cut[:, None] * o.mf
        return implied.max(axis=0)
    a = act[o.pair_rules][:, None]
    rows = o.mf[o.pair_rows]
    implied = np.minimum(a, rows) if s.implication == "min" else a * rows
    if s.aggregation == "sum":
        return implied.sum(axis=0)
    return 1.0 - (1.0 - implied).prod(axis=0)


def _matlab_defuzz(x: np.ndarray, y: np.ndarray, method: str) -> float | None:
    total = y.sum()
    if not total > 0.0:
        return None
    if method == "centroid":
        return float((x * y).sum() / total)
    if method == "bisector":
        return float(x[int(np.nonzero(np.cumsum(y) >= total / 2.0)[0][0])])
    at_peak = x[y == y.max()]
    if method == "mom":
        return float(at_peak.mean())
    pick = np.argmin if method == "som" else np.argmax  # MATLAB: smallest / largest |x|
    return float(at_peak[pick(np.abs(at_peak))])


# -- lookup table -----------------------------------------------------------------------------


#: the most grid points a lookup table may hold (5 per axis: up to 7 inputs)
MAX_TABLE_POINTS = 100_000


class LookupTable:
    """The evaluator's outputs precomputed on a grid over the inputs, interpolated linearly.

    ``max_error`` maps each output to the largest difference from the exact engine found at
    the grid cells' centres and at random points (``max_error_fraction``: the same over the
    output's span).
    """

    def __init__(self, evaluator: Evaluator, points_per_axis: int | None = None) -> None:
        n_in = len(evaluator.input_names)
        n = points_per_axis or max(5, min(129, round(20000 ** (1.0 / n_in))))
        if n**n_in > MAX_TABLE_POINTS:
            raise ValueError(
                f"a lookup table of {n} points per axis over {n_in} inputs would hold "
                f"{n**n_in:.3g} points (at most {MAX_TABLE_POINTS}); use the exact engine"
            )
        self.input_names = list(evaluator.input_names)
        self.output_names = list(evaluator.output_names)
        self.points_per_axis = n
        self._lo = [lo for lo, _ in evaluator._ranges]
        self._hi = [hi for _, hi in evaluator._ranges]
        self._step = [(hi - lo) / (n - 1) for lo, hi in evaluator._ranges]
        axes = [np.linspace(lo, hi, n) for lo, hi in evaluator._ranges]
        mesh = np.meshgrid(*axes, indexing="ij")
        grid = evaluator.evaluate_many(dict(zip(self.input_names, mesh)))
        self._tables = [grid[name].ravel().tolist() for name in self.output_names]
        self._strides = [n ** (n_in - 1 - d) for d in range(n_in)]
        self._corners = [[(c >> (n_in - 1 - d)) & 1 for d in range(n_in)] for c in range(2**n_in)]
        self._inv_step = [1.0 / st for st in self._step]
        if n_in == 2:
            self.evaluate = self._evaluate_2d  # type: ignore[method-assign]  # unrolled 2-D case
        self.max_error, self.max_error_fraction = self._measure(evaluator, axes)

    def _measure(self, evaluator: Evaluator, axes: list[np.ndarray]):
        centres = np.meshgrid(*[(a[1:] + a[:-1]) / 2.0 for a in axes], indexing="ij")
        rng = np.random.default_rng(0)
        random = [rng.uniform(lo, hi, 500) for lo, hi in evaluator._ranges]
        err = dict.fromkeys(self.output_names, 0.0)
        for pts in ([c.ravel() for c in centres], random):
            exact = evaluator.evaluate_many(dict(zip(self.input_names, pts)))
            for j in range(pts[0].size):
                got = self.evaluate({k: float(p[j]) for k, p in zip(self.input_names, pts)})
                for name in self.output_names:
                    err[name] = max(err[name], abs(got[name] - float(exact[name][j])))
        frac = {k: v / evaluator.output_span(k) for k, v in err.items()}
        return err, frac

    def _evaluate_2d(self, inputs: Mapping[str, float]) -> dict[str, float]:
        (n0, n1), last = self.input_names, self.points_per_axis - 2
        v0, v1 = float(inputs[n0]), float(inputs[n1])
        if v0 != v0 or v1 != v1:
            raise ValueError(f"inputs must be finite numbers, got {v0}, {v1}")
        lo0, lo1 = self._lo
        hi0, hi1 = self._hi
        p0 = ((lo0 if v0 < lo0 else hi0 if v0 > hi0 else v0) - lo0) * self._inv_step[0]
        p1 = ((lo1 if v1 < lo1 else hi1 if v1 > hi1 else v1) - lo1) * self._inv_step[1]
        i0, i1 = int(p0), int(p1)
        if i0 > last:
            i0 = last
        if i1 > last:
            i1 = last
        f0, f1 = p0 - i0, p1 - i1
        stride = self._strides[0]
        base = i0 * stride + i1
        out = {}
        for name, t in zip(self.output_names, self._tables):
            a, b = t[base], t[base + 1]
            c, d = t[base + stride], t[base + stride + 1]
            near = a + (b - a) * f1
            out[name] = near + (c + (d - c) * f1 - near) * f0
        return out

    def evaluate(self, inputs: Mapping[str, float]) -> dict[str, float]:
        """Interpolated outputs; inputs are clipped to their ranges like the engine's."""
        base, fracs = 0, []
        last = self.points_per_axis - 2
        for name, lo, hi, step, stride in zip(
            self.input_names, self._lo, self._hi, self._step, self._strides
        ):
            v = float(inputs[name])
            if not math.isfinite(v):
                raise ValueError(f"input {name!r} is not a finite number: {v}")
            pos = ((lo if v < lo else hi if v > hi else v) - lo) / step
            cell = int(pos)
            if cell > last:
                cell = last
            base += cell * stride
            fracs.append(pos - cell)
        weights, offsets = [], []
        for corner in self._corners:
            w, off = 1.0, base
            for bit, f, stride in zip(corner, fracs, self._strides):
                if bit:
                    w *= f
                    off += stride
                else:
                    w *= 1.0 - f
            weights.append(w)
            offsets.append(off)
        return {
            name: sum(w * table[i] for w, i in zip(weights, offsets))
            for name, table in zip(self.output_names, self._tables)
        }
