"""Options and loaders shared by several subcommands."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any


def add_geometry_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--geometry", metavar="FILE", help="platform geometry TOML (default: the shipped one)"
    )


def load_geometry(args: argparse.Namespace):
    from stewart_gui.core.geometry import PlatformGeometry

    return (
        PlatformGeometry.from_toml(args.geometry) if args.geometry else PlatformGeometry.default()
    )


def parse_numbers(text: str, count: int, what: str) -> list[float]:
    """``count`` comma-separated finite numbers from ``text`` (an option's value).

    Raises ValueError naming the option ``what`` for a wrong count, a non-number, NaN or inf.
    """
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise ValueError(f"{what} must be {count} comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be finite numbers, got {text!r}")
    return values


def require_finite(value: float, what: str) -> float:
    """``value`` if it is a finite number, else ValueError naming the option ``what``."""
    if not math.isfinite(value):
        raise ValueError(f"{what} must be a finite number, got {value}")
    return value


def print_json(data: Any) -> None:
    """JSON with NaN written as null (strict JSON has no NaN)."""

    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    print(json.dumps(clean(data), indent=2))
