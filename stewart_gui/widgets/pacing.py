"""How often a live view refreshes: fast while what it shows changes, slowly when it is still,
hardly at all when nobody can see it (a minimised or hidden window, a pane tabbed away).

A :class:`Pacer` owns the interval of one QTimer. The view tells it after each refresh whether
anything changed (:meth:`Pacer.drew`), that it is out of sight (:meth:`Pacer.unseen`), or that
the user did something (:meth:`Pacer.wake`): the next refreshes are then at full rate again.
"""

from __future__ import annotations

from PySide6.QtCore import QTimer

FAST_MS = 33  # about 30 Hz: a camera's rate
STILL_MS = 250  # nothing moved for a while: 4 Hz is enough to notice the next change
UNSEEN_MS = 500  # out of sight: only a cheap check that it still is
STILL_AFTER = 15  # refreshes without a change before slowing (half a second at 30 Hz)


class Pacer:
    """Sets ``timer``'s interval from what its view reports."""

    def __init__(
        self,
        timer: QTimer,
        *,
        fast_ms: int = FAST_MS,
        still_ms: int = STILL_MS,
        unseen_ms: int = UNSEEN_MS,
        still_after: int = STILL_AFTER,
    ) -> None:
        self.timer = timer
        self.fast_ms, self.still_ms, self.unseen_ms = fast_ms, still_ms, unseen_ms
        self.still_after = still_after
        self._unchanged = 0
        timer.setInterval(fast_ms)

    @property
    def interval_ms(self) -> int:
        return self.timer.interval()

    def drew(self, changed: bool) -> None:
        """After a refresh in view: ``changed`` says whether what it shows moved."""
        self._unchanged = 0 if changed else self._unchanged + 1
        self._set(self.still_ms if self._unchanged >= self.still_after else self.fast_ms)

    def unseen(self) -> None:
        """The view is out of sight."""
        self._unchanged = self.still_after  # back in view: one refresh, then as it changes
        self._set(self.unseen_ms)

    def wake(self, *_args) -> None:
        """The user did something the view should show at once: full rate again."""
        self._unchanged = 0
        if self.timer.interval() != self.fast_ms:
            self._set(self.fast_ms)
            if self.timer.isActive():
                self.timer.start()  # the next refresh now-ish, not at the end of a slow period

    def _set(self, ms: int) -> None:
        if self.timer.interval() != ms:
            self.timer.setInterval(ms)
