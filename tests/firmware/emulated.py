"""The real firmware on an emulated ATmega328P (firmware/sim/stewart_sim.c on simavr), and its
log read back: pin edges, UART bytes and PCA9685 register writes, all stamped with the chip's
own cycle count (16 MHz), so times and widths come from the emulated clock, not the host's."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from stewart_gui.core.boards import protocol as p

# Figures the firmware tests measured (sizes, pulse errors, easing times, frame rates), printed
# at the end of the run by conftest's pytest_terminal_summary.
FIGURES: list[str] = []
BOARDS = ("uno", "mega")
BACKENDS = ("pins", "pca9685")
F_CPU_HZ = 16_000_000
CYCLES_PER_US = F_CPU_HZ // 1_000_000


@dataclass
class Pulse:
    rise: int  # cycle
    width_us: float


@dataclass
class SimLog:
    edges: list[list[tuple[int, int]]] = field(default_factory=lambda: [[] for _ in range(6)])
    rx: list[tuple[int, int]] = field(default_factory=list)  # (cycle, byte) read by the firmware
    tx: list[tuple[int, int]] = field(default_factory=list)  # (cycle, byte) sent by it
    writes: list[tuple[int, int, int]] = field(default_factory=list)  # (cycle, reg, value)
    holds: list[tuple[int, int]] = field(default_factory=list)
    plugs: list[tuple[int, int]] = field(default_factory=list)  # (cycle, 1 in / 0 out)
    end: int = 0

    @classmethod
    def read(cls, path: Path) -> SimLog:
        log = cls()
        for line in path.read_text().splitlines():
            kind, *fields = line.split()
            v = [int(x) for x in fields]
            if kind == "E":
                log.edges[v[1]].append((v[0], v[2]))
            elif kind == "R":
                log.rx.append((v[0], v[1]))
            elif kind == "T":
                log.tx.append((v[0], v[1]))
            elif kind == "W":
                log.writes.append((v[0], v[1], v[2]))
            elif kind == "H":
                log.holds.append((v[0], v[1]))
            elif kind == "P":
                log.plugs.append((v[0], v[1]))
            elif kind == "END":
                log.end = v[0]
        return log

    def pulses(self, channel: int) -> list[Pulse]:
        """Every complete high pulse on a servo channel."""
        out = []
        rise = None
        for cycle, level in self.edges[channel]:
            if level:
                rise = cycle
            elif rise is not None:
                out.append(Pulse(rise, (cycle - rise) / CYCLES_PER_US))
                rise = None
        return out

    def first_edge(self) -> int | None:
        cycles = [e[0][0] for e in self.edges if e]
        return min(cycles) if cycles else None

    @staticmethod
    def _frames(stream: list[tuple[int, int]]) -> list[tuple[int, p.Message]]:
        """(cycle of the frame's closing delimiter, message) for every valid frame."""
        dec = p.FrameDecoder()
        out = []
        for cycle, byte in stream:
            for msg in dec.feed(bytes((byte,))):
                out.append((cycle, msg))
        return out

    def frames_in(self) -> list[tuple[int, p.Message]]:
        return self._frames(self.rx)

    def frames_out(self) -> list[tuple[int, p.Message]]:
        return self._frames(self.tx)

    def registers(self, until: int | None = None) -> dict[int, int]:
        """The PCA9685's registers as written (power-on values for the rest)."""
        regs = {0x00: 0x11, 0x01: 0x04, 0xFE: 0x1E}
        for ch in range(16):
            regs[0x06 + 4 * ch + 3] = 0x10
        for cycle, reg, value in self.writes:
            if until is None or cycle <= until:
                regs[reg] = value
        return regs


class EmulatedUno:
    """One stewart_sim process; ``pts`` is its serial port."""

    def __init__(self, sim: Path, elf: Path, log_path: Path, *args: str) -> None:
        self.log_path = log_path
        self.proc = subprocess.Popen(
            [str(sim), str(elf), "--log", str(log_path), *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.pts = ""
        for line in self.proc.stdout:
            if line.startswith("PTY "):
                self.pts = line.split()[1]
                break
        if not self.pts:
            raise RuntimeError("stewart_sim did not start: " + self.proc.stderr.read())

    def _command(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def hold_bus(self) -> None:
        """Hold the I2C bus as a stuck slave does: no START completes."""
        self._command("hold")

    def release_bus(self) -> None:
        self._command("release")

    def remove_pca9685(self) -> None:
        """Unplug the emulated PCA9685: nothing acknowledges at 0x40."""
        self._command("remove")

    def insert_pca9685(self) -> None:
        """Plug it back, in its power-on state."""
        self._command("insert")

    def stop(self) -> SimLog:
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.communicate(timeout=10)
        return SimLog.read(self.log_path)
