"""MATLAB Fuzzy Logic Toolbox ``.fis`` files: read and write Mamdani and Sugeno systems.

Read as MATLAB's readfis reads them: spaces around ``=``, ``%`` and ``#`` comment lines,
parameter vectors padded beyond what a shape takes (the extra values are ignored, as MATLAB
ignores them), empty method names meaning the default (Octave's fuzzy-logic-toolkit writes
``AndMethod=''``), MF lines taken in the order they come when an index repeats or is out of
order (with a :class:`FisWarning`), every MATLAB membership function and method. Refused, with
the line: what MATLAB does not have (custom methods and shapes, such as Octave's
``einstein_product``) and what is not a valid system.

A read system gets semantics "matlab" (MATLAB's evalfis: output sets sampled at 101 points,
discrete centroid) and outputs that default to the middle of their range when no rule fires,
as evalfis does; it has no controller binding (the controller then guesses one).

What the format cannot hold (the binding, the semantics and output sample count, units and
outputs' defaults), :func:`write_fis` keeps in ``% stewart-gui KEY {json}`` comment lines at
the top, which MATLAB skips and :func:`read_fis` reads back: a file we wrote gives the same
controller as the rule set it came from. Supported: the nine shapes of :mod:`.shapes`, AND / OR rules, weights,
negated antecedents and (Mamdani) consequents (negative indices), "don't care" (0), several
outputs. Refused, with the line number: custom methods or shapes, a negated Sugeno output.

Reading is bounded: a file over :data:`MAX_FIS_CHARS` characters is refused before parsing,
and nothing is allocated from a count in the file (``NumMFs=1e9`` is compared, not built).
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

from stewart_gui.core.fuzzy.model import (
    AGGREGATIONS,
    AND_OPS,
    DEFUZZIFICATIONS,
    IMPLICATIONS,
    OR_OPS,
    SUGENO_DEFUZZIFICATIONS,
    Binding,
    Clause,
    Consequent,
    InferenceSettings,
    Rule,
    RuleSet,
    RuleSetError,
    Term,
    Variable,
    name_problem,
)
from stewart_gui.core.fuzzy.shapes import (
    FIS_NAMES,
    OUTPUT_FUNCTIONS,
    SHAPES,
    check_output_params,
    check_params,
    output_param_names,
)

MATLAB_OUTPUT_SAMPLES = 101
#: the largest .fis read (characters); MATLAB's own examples are a few kB
MAX_FIS_CHARS = 1_000_000
#: the methods a system of each type takes when a file leaves one out or empty: MATLAB's
#: mamfis and sugfis defaults
DEFAULT_METHODS = {
    "mamdani": {
        "AndMethod": "min",
        "OrMethod": "max",
        "ImpMethod": "min",
        "AggMethod": "max",
        "DefuzzMethod": "centroid",
    },
    "sugeno": {
        "AndMethod": "prod",
        "OrMethod": "probor",
        "ImpMethod": "prod",
        "AggMethod": "sum",
        "DefuzzMethod": "wtaver",
    },
}


class FisError(ValueError):
    """A .fis file that cannot be read; the message gives the line and what is wrong."""


class FisWarning(UserWarning):
    """Something in a .fis file MATLAB reads the same way, but which looks like a slip."""


_SECTION = re.compile(r"^\[\s*(System|Input(\d+)|Output(\d+)|Rules)\s*\]$")
_KEY = re.compile(r"^(\w+)\s*=\s*(.*)$")
_MF = re.compile(r"^MF(\d+)\s*=\s*'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(\s*([^)]*)\)\s*:\s*(\d+)$")
# what .fis cannot hold, in comments: binding (Binding.to_dict), settings (semantics and
# output_samples), variables ({name: {"unit": ..., "default": ...}})
_OURS = re.compile(r"^%\s*stewart-gui\s+(\w+)\s+(.*)$")
_OUR_KEYS = ("binding", "settings", "variables")
_OUR_HEADER = [
    "% Written by stewart-gui: the '% stewart-gui' lines below say how its controller",
    "% runs this system (MATLAB skips comment lines).",
]


def _numbers(text: str, line: int) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").replace(";", " ").split()]
    except ValueError:
        raise FisError(f"line {line}: expected numbers, got [{text[:60]}]") from None


def _unquote(value: str, line: int) -> str:
    if len(value) >= 2 and value[0] == value[-1] == "'":
        return value[1:-1]
    raise FisError(f"line {line}: expected a quoted text, got {value[:60]}")


def read_fis(path: str | Path) -> RuleSet:
    """Read a ``.fis`` file into a :class:`RuleSet` (semantics "matlab").

    Raises :class:`FisError` (naming the file and the line) for anything it cannot read.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > 4 * MAX_FIS_CHARS:
            raise FisError(f"{path.name}: too large for a .fis file ({size} bytes)")
        text = path.read_text(encoding="utf-8-sig", errors="replace")  # BOM-tolerant
    except OSError as exc:
        raise FisError(f"{path.name}: cannot read it: {exc.strerror or exc}") from None
    try:
        return parse_fis(text, name=path.stem)
    except FisError as exc:
        raise FisError(f"{path.name}: {exc}") from None


def parse_fis(text: str, name: str = "fis") -> RuleSet:
    """Parse the text of a ``.fis`` file (see :func:`read_fis`)."""
    if len(text) > MAX_FIS_CHARS:
        raise FisError(f"line 1: too large for a .fis file ({len(text)} characters)")
    system: dict[str, tuple[str, int]] = {}
    variables: dict[tuple[str, int], dict] = {}
    rule_lines: list[tuple[str, int]] = []
    section = None
    current: dict | None = None
    system_line = 1
    ours: dict[str, tuple[str, int]] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        mine = _OURS.match(line)
        if mine:
            if mine.group(1) not in _OUR_KEYS or mine.group(1) in ours:
                raise FisError(
                    f"line {lineno}: unknown or repeated '% stewart-gui "
                    f"{mine.group(1)}' line (known: {', '.join(_OUR_KEYS)})"
                )
            ours[mine.group(1)] = (mine.group(2), lineno)
            continue
        if not line or line.startswith(("%", "#")):
            continue
        m = _SECTION.match(line)
        if m:
            section = m.group(1)
            current = None
            if section == "System":
                system_line = lineno
            if m.group(2) or m.group(3):
                kind = "input" if m.group(2) else "output"
                key = (kind, int(m.group(2) or m.group(3)))
                if key in variables:
                    raise FisError(f"line {lineno}: [{section}] appears twice")
                current = variables[key] = {"line": lineno, "mfs": []}
            continue
        if section is None:
            raise FisError(f"line {lineno}: text before the first [section]: {line}")
        if section == "Rules":
            rule_lines.append((line, lineno))
            continue
        mf = _MF.match(line)
        if mf and current is not None:
            # MATLAB takes MF lines in the order they come, whatever their index says
            current["mfs"].append(
                (int(mf.group(1)), mf.group(2), mf.group(3), _numbers(mf.group(4), lineno), lineno)
            )
            continue
        kv = _KEY.match(line)
        if not kv:
            raise FisError(f"line {lineno}: cannot read {line[:60]!r}")
        target = system if section == "System" else current
        if target is None:
            raise FisError(f"line {lineno}: cannot read {line[:60]!r}")
        target[kv.group(1)] = (kv.group(2).strip(), lineno)
    return _build(system, system_line, variables, rule_lines, name, ours)


def _get(d: dict, key: str, where: str, start_line: int) -> tuple[str, int]:
    if key not in d:
        raise FisError(f"line {start_line}: {where} has no {key}=")
    return d[key]


def _int(value: tuple[str, int], key: str) -> int:
    text, line = value
    try:
        number = float(text)
        if number != int(number):
            raise ValueError
        return int(number)
    except (ValueError, OverflowError):
        raise FisError(f"line {line}: {key} must be a whole number, got {text[:60]}") from None


def _method(system: dict, key: str, allowed: tuple[str, ...], kind: str) -> str:
    """A method name; missing or empty (Octave writes ``''``) means MATLAB's default."""
    if key not in system:
        return DEFAULT_METHODS[kind][key]
    value = _unquote(*system[key]).strip()
    if not value:
        return DEFAULT_METHODS[kind][key]
    if value not in allowed:
        raise FisError(
            f"line {system[key][1]}: {key} {value[:40]!r} is not one of MATLAB's methods "
            f"for a {kind} system ({', '.join(allowed)})"
        )
    return value


def _build(
    system: dict,
    first: int,
    variables: dict,
    rule_lines: list,
    name: str,
    ours: dict[str, tuple[str, int]],
) -> RuleSet:
    if not system:
        raise FisError(f"line {first}: no [System] section, or an empty one")
    fis_type = _unquote(*_get(system, "Type", "[System]", first)).strip().lower()
    if fis_type not in ("mamdani", "sugeno"):
        raise FisError(
            f"line {system['Type'][1]}: Type must be 'mamdani' or 'sugeno' (MATLAB's two "
            f"kinds), got {fis_type[:40]!r}"
        )
    n_in = _int(_get(system, "NumInputs", "[System]", first), "NumInputs")
    n_out = _int(_get(system, "NumOutputs", "[System]", first), "NumOutputs")
    sugeno = fis_type == "sugeno"
    settings = InferenceSettings(
        kind=fis_type,
        and_op=_method(system, "AndMethod", AND_OPS, fis_type),
        or_op=_method(system, "OrMethod", OR_OPS, fis_type),
        implication=_method(system, "ImpMethod", IMPLICATIONS, fis_type),
        aggregation=_method(system, "AggMethod", AGGREGATIONS, fis_type),
        defuzzification=_method(
            system,
            "DefuzzMethod",
            SUGENO_DEFUZZIFICATIONS if sugeno else DEFUZZIFICATIONS,
            fis_type,
        ),
        output_samples=MATLAB_OUTPUT_SAMPLES,
        semantics="matlab",
    )
    for kind, count in (("input", n_in), ("output", n_out)):
        present = sum(1 for k in variables if k[0] == kind)
        if count > present:  # say so before looking for a million missing sections
            missing = next(i for i in range(1, present + 2) if (kind, i) not in variables)
            line = system["NumInputs" if kind == "input" else "NumOutputs"][1]
            raise FisError(
                f"line {line}: Num{kind.title()}s={count} but [{kind.title()}{missing}] is missing"
            )
    inputs = [_variable(variables, "input", i, None) for i in range(1, n_in + 1)]
    outputs = [
        _variable(variables, "output", i, n_in if sugeno else None) for i in range(1, n_out + 1)
    ]
    extra = sorted(k for k in variables if k[1] > (n_in if k[0] == "input" else n_out))
    if extra:
        kind, i = extra[0]
        raise FisError(
            f"line {variables[extra[0]]['line']}: [{kind.title()}{i}] beyond Num{kind.title()}s"
        )
    rules = [_rule(text, line, inputs, outputs, sugeno) for text, line in rule_lines]
    if "NumRules" in system and _int(system["NumRules"], "NumRules") != len(rules):
        raise FisError(
            f"line {system['NumRules'][1]}: NumRules is "
            f"{_int(system['NumRules'], 'NumRules')} but [Rules] has {len(rules)}"
        )
    title = _unquote(*system["Name"]) if "Name" in system else name
    rs = RuleSet(
        title,
        inputs,
        outputs,
        rules,
        settings,
        description=f"Imported from a MATLAB .fis file ({name}).",
    )
    _apply_ours(rs, ours)
    errors = rs.errors()
    if errors:
        # name the comment line when the problem comes from one
        source = {"binding": "binding", "settings": "settings", "default": "variables"}
        key = source.get(errors[0].code)
        prefix = f"line {ours[key][1]}: " if key in ours else ""
        raise FisError(prefix + errors[0].message)
    return rs


def _apply_ours(rs: RuleSet, ours: dict[str, tuple[str, int]]) -> None:
    """Restore what :func:`format_fis` kept in ``% stewart-gui`` lines."""
    parsed = {}
    for key, (text, line) in ours.items():
        try:
            parsed[key] = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FisError(
                f"line {line}: '% stewart-gui {key}' is not valid JSON: {exc.msg}"
            ) from None
        if not isinstance(parsed[key], dict):
            raise FisError(f"line {line}: '% stewart-gui {key}' must be a JSON object")
    if "binding" in parsed:
        try:
            rs.binding = Binding.from_dict(parsed["binding"])
        except RuleSetError as exc:
            raise FisError(f"line {ours['binding'][1]}: {exc}") from None
    settings = parsed.get("settings", {})
    extra = set(settings) - {"semantics", "output_samples"}
    if extra:
        raise FisError(
            f"line {ours['settings'][1]}: unknown setting(s) "
            f"{', '.join(sorted(extra))} (the .fis [System] holds the others)"
        )
    for key, value in settings.items():
        setattr(rs.settings, key, value)
    for vname, props in parsed.get("variables", {}).items():
        line = ours["variables"][1]
        try:
            v = rs.variable(vname)
        except KeyError:
            raise FisError(f"line {line}: no variable named {vname!r}") from None
        if not isinstance(props, dict) or set(props) - {"unit", "default"}:
            raise FisError(f"line {line}: {vname!r} may have only a unit and a default")
        if not isinstance(props.get("unit", ""), str):
            raise FisError(f"line {line}: the unit of {vname!r} must be a text")
        default = props.get("default")
        if default is not None and (
            isinstance(default, bool) or rs.is_input(vname) or not isinstance(default, (int, float))
        ):
            raise FisError(
                f"line {line}: the default of {vname!r} must be a number, and "
                "only an output has one"
            )
        v.unit = props.get("unit", "")
        v.default = None if default is None else float(default)


def _variable(variables: dict, kind: str, index: int, sugeno_inputs: int | None) -> Variable:
    """One [InputN]/[OutputN]; ``sugeno_inputs``: for a Sugeno output, the number of inputs
    (its terms are output functions)."""
    section = f"[{kind.title()}{index}]"
    if (kind, index) not in variables:
        raise FisError(f"line 1: {section} is missing")
    v = variables[(kind, index)]
    start = v["line"]
    name = _unquote(*_get(v, "Name", section, start))
    rng_text, rng_line = _get(v, "Range", section, start)
    rng = _numbers(rng_text.strip().removeprefix("[").removesuffix("]"), rng_line)
    if len(rng) != 2 or not rng[0] < rng[1]:
        raise FisError(f"line {rng_line}: Range must be [lo hi] with lo < hi, got {rng_text[:60]}")
    n_mfs = _int(_get(v, "NumMFs", section, start), "NumMFs")
    mfs = v["mfs"]
    if n_mfs != len(mfs):
        raise FisError(
            f"line {v['NumMFs'][1]}: NumMFs={n_mfs} but {section} has {len(mfs)} MF line(s)"
        )
    indices = [m[0] for m in mfs]
    if indices != list(range(1, len(mfs) + 1)):
        warnings.warn(
            FisWarning(
                f"{section} (line {start}): MF lines numbered {indices} are read in the order "
                "they come, as MATLAB reads them"
            ),
            stacklevel=4,
        )
    terms = []
    for i, (_index, term_name, fis_shape, params, line) in enumerate(mfs, start=1):
        if sugeno_inputs is not None:
            shape = fis_shape
            if shape not in OUTPUT_FUNCTIONS:
                raise FisError(
                    f"line {line}: a Sugeno output takes 'constant' or 'linear' functions, "
                    f"not {fis_shape[:40]!r}"
                )
            want = len(output_param_names(shape, sugeno_inputs))
            params = _unpad(params, want, line, f"MF{i} {term_name!r}")
            why = check_output_params(shape, params, sugeno_inputs)
        else:
            shape = FIS_NAMES.get(fis_shape)
            if shape is None:
                raise FisError(
                    f"line {line}: membership function {fis_shape[:40]!r} is not one of "
                    f"MATLAB's (known: {', '.join(FIS_NAMES)})"
                )
            params = _unpad(params, len(SHAPES[shape].param_names), line, f"MF{i} {term_name!r}")
            why = check_params(shape, params)
        if why:
            raise FisError(f"line {line}: MF{i} {term_name!r}: {why}")
        why = name_problem(term_name)
        if why:
            raise FisError(f"line {line}: MF{i}: {why}")
        terms.append(Term(term_name, shape, params))
    why = name_problem(name)
    if why:
        raise FisError(f"line {v['Name'][1]}: {why}")
    return Variable(name, (rng[0], rng[1]), terms)


def _unpad(params: list[float], want: int, line: int, what: str) -> list[float]:
    """The first ``want`` parameters: MATLAB pads parameter vectors (``trimf [-10 0 10 0]``)
    and uses only what the function takes; too few is an error."""
    if len(params) < want:
        raise FisError(f"line {line}: {what} takes {want} parameters, got {len(params)}")
    if any(p != 0.0 for p in params[want:]):
        warnings.warn(
            FisWarning(
                f"line {line}: {what}: parameters after the first {want} are ignored, "
                f"as MATLAB ignores them: {params[want:]}"
            ),
            stacklevel=5,
        )
    return params[:want]


def _rule(
    text: str, line: int, inputs: list[Variable], outputs: list[Variable], sugeno: bool
) -> Rule:
    m = _RULE.match(text)
    if not m:
        raise FisError(
            f"line {line}: cannot read rule {text[:60]!r} "
            "(expected 'in1 in2 ..., out1 ... (weight) : 1|2')"
        )
    try:
        ants = [int(v) for v in m.group(1).split()]
        cons = [int(v) for v in m.group(2).split()]
        weight = float(m.group(3))
    except ValueError:
        raise FisError(f"line {line}: rule indices must be integers: {text[:60]!r}") from None
    if len(ants) != len(inputs) or len(cons) != len(outputs):
        raise FisError(
            f"line {line}: rule has {len(ants)} input and {len(cons)} output "
            f"indices, the system has {len(inputs)} and {len(outputs)}"
        )
    connection = int(m.group(4)) if len(m.group(4)) < 4 else 0
    if connection not in (1, 2):
        raise FisError(f"line {line}: connection must be 1 (AND) or 2 (OR), got {connection}")
    clauses = []
    for var, idx in zip(inputs, ants):
        if idx == 0:
            continue
        if abs(idx) > len(var.terms):
            raise FisError(
                f"line {line}: input {var.name!r} has {len(var.terms)} terms, "
                f"rule names term {abs(idx)}"
            )
        clauses.append(Clause(var.name, var.terms[abs(idx) - 1].name, idx < 0))
    consequents = []
    for var, idx in zip(outputs, cons):
        if idx == 0:
            continue
        if idx < 0 and sugeno:
            raise FisError(f"line {line}: a Sugeno output cannot be negated (output index {idx})")
        if abs(idx) > len(var.terms):
            raise FisError(
                f"line {line}: output {var.name!r} has {len(var.terms)} terms, "
                f"rule names term {abs(idx)}"
            )
        consequents.append(Consequent(var.name, var.terms[abs(idx) - 1].name, idx < 0))
    if not clauses or not consequents:
        raise FisError(f"line {line}: rule has no {'input' if not clauses else 'output'} term")
    if not 0.0 <= weight <= 1.0:
        raise FisError(f"line {line}: weight must be in [0, 1], got {weight}")
    return Rule(clauses, consequents, "and" if connection == 1 else "or", weight)


def _num(v: float) -> str:
    text = repr(float(v))
    return text.removesuffix(".0")


def format_fis(ruleset: RuleSet) -> str:
    """The ``.fis`` text of a rule set (refuses what the format cannot hold)."""
    problems = ruleset.errors()
    if problems:
        raise ValueError(f"rule set {ruleset.name!r} is not valid: {problems[0].message}")
    s = ruleset.settings
    names = (
        [ruleset.name]
        + [v.name for v in [*ruleset.inputs, *ruleset.outputs]]
        + [t.name for v in [*ruleset.inputs, *ruleset.outputs] for t in v.terms]
    )
    for n in names:
        why = name_problem(n)
        if why and not (n is ruleset.name and n and "'" not in n and n.isprintable()):
            raise ValueError(f"cannot write {n!r} to a .fis file: {why}")
    sugeno = ruleset.is_sugeno

    def fis_shape(v: Variable, shape: str) -> str:
        return shape if sugeno and not ruleset.is_input(v.name) else SHAPES[shape].fis_name

    lines = [
        *_our_lines(ruleset),
        "[System]",
        f"Name='{ruleset.name}'",
        f"Type='{'sugeno' if sugeno else 'mamdani'}'",
        "Version=2.0",
        f"NumInputs={len(ruleset.inputs)}",
        f"NumOutputs={len(ruleset.outputs)}",
        f"NumRules={len(ruleset.rules)}",
        f"AndMethod='{s.and_op}'",
        f"OrMethod='{s.or_op}'",
        f"ImpMethod='{s.implication}'",
        f"AggMethod='{s.aggregation}'",
        f"DefuzzMethod='{s.defuzzification}'",
        "",
    ]
    for kind, group in (("Input", ruleset.inputs), ("Output", ruleset.outputs)):
        for i, v in enumerate(group, start=1):
            lines += [
                f"[{kind}{i}]",
                f"Name='{v.name}'",
                f"Range=[{_num(v.range[0])} {_num(v.range[1])}]",
                f"NumMFs={len(v.terms)}",
            ]
            lines += [
                f"MF{j}='{t.name}':'{fis_shape(v, t.shape)}',"
                f"[{' '.join(_num(p) for p in t.params)}]"
                for j, t in enumerate(v.terms, start=1)
            ]
            lines.append("")
    lines.append("[Rules]")
    for number, r in enumerate(ruleset.rules, start=1):
        ants = []
        for v in ruleset.inputs:
            mine = [c for c in r.antecedents if c.variable == v.name]
            if len(mine) > 1:
                raise ValueError(
                    f"rule {number} names input {v.name!r} twice, which .fis cannot hold"
                )
            idx = v.term_names().index(mine[0].term) + 1 if mine else 0
            ants.append(-idx if mine and mine[0].negated else idx)
        cons = []
        for v in ruleset.outputs:
            then = [c for c in r.consequents if c.variable == v.name]
            idx = v.term_names().index(then[0].term) + 1 if then else 0
            cons.append(-idx if then and then[0].negated else idx)
        conn = 1 if r.connective == "and" or len(r.antecedents) == 1 else 2
        lines.append(
            f"{' '.join(map(str, ants))}, {' '.join(map(str, cons))} ({_num(r.weight)}) : {conn}"
        )
    return "\n".join(lines) + "\n"


def _our_lines(ruleset: RuleSet) -> list[str]:
    """The ``% stewart-gui`` lines for what differs from a plain .fis read (none for one)."""

    def dump(obj) -> str:
        return json.dumps(obj, ensure_ascii=False)

    found = []
    if ruleset.binding is not None:
        found.append(f"% stewart-gui binding {dump(ruleset.binding.to_dict())}")
    s = ruleset.settings
    if (s.semantics, s.output_samples) != ("matlab", MATLAB_OUTPUT_SAMPLES):
        found.append(
            "% stewart-gui settings "
            f"{dump({'semantics': s.semantics, 'output_samples': s.output_samples})}"
        )
    props = {}
    for v in (*ruleset.inputs, *ruleset.outputs):
        p = {
            **({"unit": v.unit} if v.unit else {}),
            **({"default": v.default} if v.default is not None else {}),
        }
        if p:
            props[v.name] = p
    if props:
        found.append(f"% stewart-gui variables {dump(props)}")
    return [*_OUR_HEADER, *found, ""] if found else []


def write_fis(ruleset: RuleSet, path: str | Path) -> None:
    """Write a rule set as a MATLAB ``.fis`` file.

    The file keeps shapes, rules, weights and methods; what MATLAB's format has no place for
    (the controller binding, the semantics and output sample count, units, outputs'
    ``default``) goes in ``% stewart-gui`` comment lines that MATLAB skips and
    :func:`read_fis` restores. MATLAB itself evaluates the file with its own semantics.
    """
    Path(path).write_text(format_fis(ruleset), encoding="utf-8")
