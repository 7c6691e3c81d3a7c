"""TOML reading on every supported Python: ``tomllib`` from 3.11, the ``tomli`` backport before.

Import ``loads``, ``load`` and ``TOMLDecodeError`` from here, never ``tomllib`` directly, so the
app runs on Python 3.10 (pyproject declares ``tomli; python_version < '3.11'``).
"""

from __future__ import annotations

import sys

if sys.version_info >= (3, 11):
    from tomllib import TOMLDecodeError, load, loads
else:  # pragma: no cover - exercised by CI's Python 3.10 run
    from tomli import TOMLDecodeError, load, loads

__all__ = ["TOMLDecodeError", "load", "loads"]
