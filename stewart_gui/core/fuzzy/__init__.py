"""Fuzzy control: the rule-set model, the paper's presets, the compiled engine, .fis files.

- ``RuleSet`` (model.py): a Mamdani or Sugeno system: inputs/outputs (``Variable`` with
  ``Term`` s), ``Rule`` s, ``InferenceSettings`` (``kind``), an optional controller
  ``Binding``; edits are command objects in ``edits.py`` (``apply``, ``inverse``,
  ``description``; the ``move_vertex``/``set_params``/... methods are shorthands) that apply
  or raise ``EditRefused`` with the reason; ``changed`` (psygnal) follows each edit;
  ``validate()`` and ``coverage_gaps()``; ``to_json()`` / ``RuleSet.from_json()`` / ``load``
  / ``save``.
- ``preset_names()``: every shipped rule set (the paper's four, ``PRESET_NAMES``, then the
  others in ``resources/presets``, e.g. tuned-pd); ``load_preset(name)`` for any of them;
  ``load_ruleset(name_or_path)`` also reads .json and .fis files.
- ``compile_ruleset(rs)`` -> ``Evaluator``: ``evaluate``, ``evaluate_many``, ``infer`` (firing
  strengths, memberships, term cuts, aggregated sets, defaulted outputs), ``lookup_table``.
- ``read_fis`` / ``write_fis`` / ``parse_fis`` / ``format_fis`` (``FisError``,
  ``FisWarning``); ``to_skfuzzy(rs)`` (Mamdani only).
- ``SHAPES`` and ``shapes.evaluate_mf`` for drawing terms.

Import-light on purpose (numpy and psygnal only): scikit-fuzzy is imported only by
:func:`to_skfuzzy` (``stewart_gui.core.fuzzy.skfuzzy_bridge``), so the GUI starts fast.
"""

from __future__ import annotations

from stewart_gui.core.fuzzy.engine import Evaluator, Inference, LookupTable, compile_ruleset
from stewart_gui.core.fuzzy.fis import (
    FisError,
    FisWarning,
    format_fis,
    parse_fis,
    read_fis,
    write_fis,
)
from stewart_gui.core.fuzzy.model import (
    Binding,
    Clause,
    Consequent,
    CoverageGap,
    EditRefused,
    InferenceSettings,
    InputBinding,
    Issue,
    Rule,
    RuleSet,
    RuleSetError,
    Term,
    Variable,
)
from stewart_gui.core.fuzzy.presets import (
    PRESET_NAMES,
    load_preset,
    load_ruleset,
    preset_names,
)
from stewart_gui.core.fuzzy.shapes import SHAPES


def to_skfuzzy(ruleset: RuleSet):
    """The equivalent ``skfuzzy.control.ControlSystem`` (imports scikit-fuzzy)."""
    from stewart_gui.core.fuzzy.skfuzzy_bridge import to_skfuzzy as build

    return build(ruleset)


__all__ = [
    "PRESET_NAMES",
    "SHAPES",
    "Binding",
    "Clause",
    "Consequent",
    "CoverageGap",
    "EditRefused",
    "Evaluator",
    "FisError",
    "FisWarning",
    "Inference",
    "InferenceSettings",
    "InputBinding",
    "Issue",
    "LookupTable",
    "Rule",
    "RuleSet",
    "RuleSetError",
    "Term",
    "Variable",
    "compile_ruleset",
    "format_fis",
    "load_preset",
    "load_ruleset",
    "parse_fis",
    "preset_names",
    "read_fis",
    "to_skfuzzy",
    "write_fis",
]
