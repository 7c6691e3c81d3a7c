"""The shipped rule sets (``resources/presets/*.json``: the paper's four controllers and any
others, such as the tuned Fuzzy PD), and :func:`load_ruleset` for any source of a rule set."""

from __future__ import annotations

from pathlib import Path

from stewart_gui.core.fuzzy.model import RuleSet
from stewart_gui.data_files import resources_dir

PRESET_NAMES = ("fuzzy1", "fuzzy2", "fuzzy3", "fuzzy-pd")
"""The paper's four controllers (every one is shipped; :func:`preset_names` lists all)."""


def preset_names() -> tuple[str, ...]:
    """Every shipped rule set, by name: the paper's four first, then the others sorted.

    Found in the ``presets`` resource folder, so a preset added there needs no code change.
    """
    found = {p.stem for p in (resources_dir() / "presets").glob("*.json")}
    return (*(n for n in PRESET_NAMES if n in found), *sorted(found - set(PRESET_NAMES)))


def load_preset(name: str) -> RuleSet:
    """A fresh copy of a shipped rule set (one of :func:`preset_names`, e.g. fuzzy-pd)."""
    names = preset_names()
    if name not in names:
        raise ValueError(f"unknown preset {name!r} (known: {', '.join(names)})")
    return RuleSet.load(resources_dir() / "presets" / f"{name}.json")


def load_ruleset(name_or_path: str | Path) -> RuleSet:
    """A rule set from a preset name, a rule-set ``.json`` file or a MATLAB ``.fis`` file."""
    from stewart_gui.core.fuzzy.fis import read_fis

    text = str(name_or_path)
    names = preset_names()
    if text in names:
        return load_preset(text)
    path = Path(text)
    if path.suffix.lower() == ".fis":
        return read_fis(path)
    if path.suffix.lower() == ".json":
        return RuleSet.load(path)
    raise ValueError(
        f"not a rule set: {text!r} (use a preset: {', '.join(names)}; or a .json or .fis file)"
    )
