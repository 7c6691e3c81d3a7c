"""Seeded mutation campaigns against the rule-set readers (.json and .fis).

Each campaign mutates real files (the shipped presets, the test .fis files) with a seeded
generator and reads every result the way the app does: parse, then ``validate()`` with the
coverage check, then, for a valid set, compile and evaluate once. The only exception allowed
is the reader's own error type (RuleSetError, FisError); every read's CPU time is measured (the
machine may be shared: wall time would count the waits) and its peak memory traced. A short
campaign runs by default; 8,000 files per reader under ``slow``.
"""

from __future__ import annotations

import json
import random
import time
import tracemalloc
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from stewart_gui.core.fuzzy import RuleSet, RuleSetError, compile_ruleset, load_preset
from stewart_gui.core.fuzzy.fis import FisError, FisWarning, parse_fis

DATA = Path(__file__).parent / "data"
FIS_SEEDS = [p.read_text() for p in sorted(DATA.rglob("*.fis"))]
JSON_SEEDS = [load_preset(n).to_json() for n in ("fuzzy-pd", "fuzzy1")]
MAX_SECONDS = 2.0
MAX_BYTES = 500 * 2**20

TOKENS = [
    "1e9",
    "1e400",
    "-1e400",
    "nan",
    "NaN",
    "Infinity",
    "-0",
    "0",
    "-1",
    "999999999",
    "9" * 5000,
    "[",
    "]",
    "{",
    "}",
    "'",
    '"',
    ",",
    ":",
    "=",
    "\n",
    "\u2028",
    "\x00",
    "%",
    "#",
    "[" * 3000,
    "{" * 3000,
    "''",
    "null",
    "true",
    "[]",
    "{}",
    '"x"',
    "NumMFs=1000000000",
    "NumInputs=100000000",
    "NumRules=1e9",
    "MF1='a':'trimf',[0 1 2]",
    "1 1, 1 (1) : 1",
    "Type='sugeno'",
    "'linear'",
    "'constant'",
]


def mutate(text: str, rng: random.Random) -> str:
    """One to three random edits: replace, delete, duplicate, insert a token, swap lines."""
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(6)
        i = rng.randrange(len(text) + 1)
        j = min(len(text), i + rng.randint(0, 12))
        if op == 0:
            text = text[:i] + rng.choice(TOKENS) + text[j:]
        elif op == 1:
            text = text[:i] + text[j:]
        elif op == 2:
            text = text[:j] + text[i:j] * rng.randint(2, 50) + text[j:]
        elif op == 3 and text:
            k = rng.randrange(len(text))
            text = text[:k] + chr(rng.randrange(32, 127)) + text[k + 1 :]
        elif op == 4:
            lines = text.split("\n")
            a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        else:  # a number somewhere becomes an extreme one
            digits = [k for k, c in enumerate(text) if c.isdigit()]
            if digits:
                k = rng.choice(digits)
                text = text[:k] + rng.choice(["1e308", "-1e308", "1e-320", "4e9"]) + text[k + 1 :]
    return text


def _random_value(rng: random.Random, depth: int = 0):
    pick = rng.randrange(12)
    if pick == 0:
        return None
    if pick == 1:
        return rng.choice([True, False])
    if pick == 2:
        return rng.choice([0, -1, 1, 3, 10**400, -(10**30), 2**63])
    if pick == 3:
        return rng.choice([1e308, -1e308, 0.5, -0.0, 1e-320])
    if pick == 4:
        return rng.choice(["", "x", "min", "sugeno", "linear", "constant", "a\nb", "\u2028"])
    if pick == 5 and depth < 3:
        return [_random_value(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    if pick == 6 and depth < 3:
        return {rng.choice(["name", "x", "params"]): _random_value(rng, depth + 1)}
    if pick == 7:
        value: object = 1
        for _ in range(rng.choice([10, 500, 3000])):
            value = [value]
        return value
    return rng.choice(["triangle", "and", "or", "per-axis", "two-axis", "error", [0, 1, 2]])


def mutate_json(text: str, rng: random.Random) -> str:
    """Half the time a text mutation; else a node of the document replaced by a random value."""
    if rng.random() < 0.5:
        return mutate(text, rng)
    data = json.loads(text)
    nodes = []

    def walk(node):
        if isinstance(node, dict):
            for k in node:
                nodes.append((node, k))
                walk(node[k])
        elif isinstance(node, list):
            for i in range(len(node)):
                nodes.append((node, i))
                walk(node[i])

    walk(data)
    for _ in range(rng.randint(1, 3)):
        parent, key = rng.choice(nodes)
        parent[key] = _random_value(rng)
    try:
        return json.dumps(data)
    except (RecursionError, ValueError):
        return text


def read_json(text: str) -> RuleSet:
    return RuleSet.from_json(text)


def read_fis(text: str) -> RuleSet:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FisWarning)
        return parse_fis(text)


@dataclass
class Campaign:
    files: int = 0
    refused: int = 0
    readable: int = 0
    compiled: int = 0
    unexpected: list[str] = field(default_factory=list)
    slowest_s: float = 0.0
    peak_bytes: int = 0


def run_campaign(reader, own_error, seeds: list[str], n: int, seed: int) -> Campaign:
    rng = random.Random(seed)
    mutator = mutate_json if reader is read_json else mutate
    result = Campaign()
    tracemalloc.start()
    try:
        for _ in range(n):
            text = mutator(rng.choice(seeds), rng)
            tracemalloc.reset_peak()
            t0 = time.process_time()  # CPU time: on a shared machine wall time includes waits
            try:
                rs = reader(text)
            except own_error as exc:
                assert str(exc)
                result.refused += 1
            except Exception as exc:  # noqa: BLE001 - the campaign counts these
                result.unexpected.append(f"read: {type(exc).__name__}: {exc!s:.80}")
            else:
                result.readable += 1
                try:
                    issues = rs.validate()
                    if not any(i.severity == "error" for i in issues):
                        ev = compile_ruleset(rs)
                        ev.evaluate({v.name: sum(v.range) / 2 for v in rs.inputs})
                        result.compiled += 1
                except Exception as exc:  # noqa: BLE001
                    result.unexpected.append(f"after read: {type(exc).__name__}: {exc!s:.80}")
            result.slowest_s = max(result.slowest_s, time.process_time() - t0)
            result.peak_bytes = max(result.peak_bytes, tracemalloc.get_traced_memory()[1])
            result.files += 1
    finally:
        tracemalloc.stop()
    return result


def _check(c: Campaign) -> None:
    print(
        f"{c.files} files: {c.refused} refused, {c.readable} readable, {c.compiled} compiled; "
        f"unexpected {len(c.unexpected)}; slowest {c.slowest_s:.3f} s CPU; "
        f"peak {c.peak_bytes / 2**20:.1f} MB"
    )
    assert c.unexpected == []
    assert c.slowest_s < MAX_SECONDS
    assert c.peak_bytes < MAX_BYTES
    assert c.refused and c.readable  # the campaign reached both sides


@pytest.mark.parametrize(
    "reader, error, seeds",
    [(read_json, RuleSetError, JSON_SEEDS), (read_fis, FisError, FIS_SEEDS)],
    ids=["json", "fis"],
)
def test_short_mutation_campaign(reader, error, seeds):
    _check(run_campaign(reader, error, seeds, n=300, seed=11))


@pytest.mark.slow
@pytest.mark.parametrize(
    "reader, error, seeds",
    [(read_json, RuleSetError, JSON_SEEDS), (read_fis, FisError, FIS_SEEDS)],
    ids=["json", "fis"],
)
def test_8000_file_mutation_campaign(reader, error, seeds):
    _check(run_campaign(reader, error, seeds, n=8000, seed=2026))


def test_a_billion_mfs_is_refused_without_building_them():
    text = (DATA / "tipper.fis").read_text().replace("NumMFs=2", "NumMFs=1000000000")
    tracemalloc.start()
    try:
        with pytest.raises(FisError, match=r"line 25: NumMFs=1000000000 but \[Input2\] has 2"):
            parse_fis(text)
        assert tracemalloc.get_traced_memory()[1] < 5 * 2**20
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(
    "text, expected",
    [
        ("[" * 100000, "nested too deeply"),
        ('{"schema_version": 1e999}', "schema_version"),
        ('{"schema_version": ' + "9" * 5000 + "}", "not valid JSON"),
    ],
)
def test_hostile_json_is_a_rule_set_error(text, expected):
    with pytest.raises(RuleSetError, match=expected):
        RuleSet.from_json(text)
