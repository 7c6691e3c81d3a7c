"""A serial device on a real pseudo-terminal whose far end is a small Python responder, for
boards we cannot build here (Maestro, SSC-32): the drivers use real pyserial on a real tty.

Pseudo-terminals are POSIX-only: on Windows the tests that need ``pty_device`` skip (the rest of
the folder still runs), so nothing POSIX is imported at the top.
"""

from __future__ import annotations

import os
import select
import sys
import threading

import pytest

HAS_PTY = sys.platform != "win32"


class PtyDevice:
    """``respond(data) -> bytes`` sees every chunk the host writes and returns the reply."""

    def __init__(self, respond) -> None:
        import tty  # POSIX only

        self.respond = respond
        self.received = bytearray()
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._stop = threading.Event()
        self.reading = threading.Event()  # clear it and the far end stops reading (a hung board)
        self.reading.set()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            if not self.reading.wait(0.01):
                continue
            ready, _, _ = select.select([self.master], [], [], 0.01)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            self.received += data
            reply = self.respond(bytes(data))
            if reply:
                os.write(self.master, reply)

    def unplug(self) -> None:
        """Gone for good, as a pulled USB cable: the host's next I/O fails."""
        self._stop.set()
        self._thread.join(timeout=5)
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


def require_pty() -> None:
    """Skip the calling test where there are no pseudo-terminals (Windows)."""
    if not HAS_PTY:
        pytest.skip("needs a POSIX pseudo-terminal (os.openpty), which Windows lacks")


@pytest.fixture
def pty_device():
    require_pty()
    devices: list[PtyDevice] = []

    def make(respond) -> PtyDevice:
        dev = PtyDevice(respond)
        devices.append(dev)
        return dev

    yield make
    for dev in devices:
        dev.unplug()
