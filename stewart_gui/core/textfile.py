"""Reading a user's text file with a size limit, so no file can exhaust memory or time."""

from __future__ import annotations

import os
from pathlib import Path


def read_text_limited(path: str | Path, limit_bytes: int, error: type[Exception]) -> str:
    """The UTF-8 text of ``path``; a file over ``limit_bytes`` is refused unread and one that is
    not UTF-8 is refused, both with ``error`` naming the file (a missing file stays an OSError)."""
    path = Path(path)
    with path.open("rb") as fh:
        # Never more than the limit, and no limit-sized buffer for a small file.
        raw = fh.read(min(os.fstat(fh.fileno()).st_size, limit_bytes) + 1)
    if len(raw) > limit_bytes:
        raise error(f"{path}: larger than {limit_bytes // 1000} kB")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
