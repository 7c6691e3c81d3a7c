"""Malformed files never get further than a clear error (hypothesis)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_gui.core.fuzzy import RuleSet, RuleSetError, load_preset
from stewart_gui.core.fuzzy.fis import FisError, parse_fis

TIPPER = (Path(__file__).parent / "data" / "tipper.fis").read_text()
PRESET = load_preset("fuzzy-pd").to_dict()

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p in _paths(PRESET) if p]


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(PATHS), json_values)
def test_any_damaged_rule_set_json_is_refused_or_reported_never_crashes(path, value):
    data = copy.deepcopy(PRESET)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        rs = RuleSet.from_json(json.dumps(data))
    except RuleSetError:
        return
    for issue in rs.validate(coverage=False):  # a readable set: validation copes with anything
        assert issue.message


@settings(max_examples=150, deadline=None)
@given(st.integers(0, len(TIPPER) - 1), st.integers(0, 40), st.text(max_size=12))
def test_any_damaged_fis_is_refused_with_a_fis_error(start, length, replacement):
    text = TIPPER[:start] + replacement + TIPPER[start + length :]
    try:
        parse_fis(text)
    except FisError as exc:
        assert str(exc)
