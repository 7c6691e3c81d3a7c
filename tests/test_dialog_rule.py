"""Every dialog of the application goes through stewart_gui.widgets.dialogs, whose dialogs never
block the E-STOP (a static QFileDialog / QInputDialog call would open a modal, possibly native,
dialog over a running loop)."""

from __future__ import annotations

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "stewart_gui"
MODAL_CALLS = re.compile(
    r"\b(QFileDialog\.get\w+|QInputDialog\.get\w+|QColorDialog\.getColor|QFontDialog\.getFont)\("
)


def test_no_widget_opens_a_modal_static_dialog():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name in ("dialogs.py",):
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if MODAL_CALLS.search(line):
                offenders.append(f"{path.relative_to(PACKAGE)}:{number}: {line.strip()}")
    assert not offenders, "use stewart_gui.widgets.dialogs instead:\n" + "\n".join(offenders)
