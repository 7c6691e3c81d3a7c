"""The real firmware built with avr-gcc and the Arduino AVR core, both backends, for the Uno
(ATmega328P) and the Mega 2560, with the Arduino IDE's flags (firmware/Makefile)."""

from __future__ import annotations

import subprocess

import pytest

from tests.firmware.emulated import BACKENDS, BOARDS, FIGURES

# The boards' memories (datasheets; boards.txt: flash less the bootloader).
FLASH_BYTES = {"uno": 32256, "mega": 253952}
RAM_BYTES = {"uno": 2048, "mega": 8192}


def sections(elf) -> dict[str, int]:
    """avr-size -A: section name -> size in bytes."""
    out = subprocess.run(
        ["avr-size", "-A", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    sizes = {}
    for line in out.splitlines():
        fields = line.split()
        if len(fields) >= 2 and fields[0].startswith(".") and fields[1].isdigit():
            sizes[fields[0]] = int(fields[1])
    return sizes


@pytest.mark.parametrize("board", BOARDS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_firmware_builds_fits_and_leaves_ram_for_the_stack(avr_builds, board, backend):
    out = avr_builds / f"{board}-{backend}"
    elf, hex_file = out / "stewart_servo.elf", out / "stewart_servo.hex"
    assert hex_file.is_file() and hex_file.read_text().startswith(":")
    assert hex_file.read_text().rstrip().endswith(":00000001FF")  # Intel HEX end record
    s = sections(elf)
    flash = s[".text"] + s.get(".data", 0)  # .data's initial values live in flash too
    ram = s.get(".data", 0) + s.get(".bss", 0) + s.get(".noinit", 0)
    flash_pct = 100 * flash / FLASH_BYTES[board]
    ram_pct = 100 * ram / RAM_BYTES[board]
    FIGURES.append(
        f"{board}-{backend}: flash {flash} B ({flash_pct:.1f}% of {FLASH_BYTES[board]}), "
        f"RAM {ram} B ({ram_pct:.1f}% of {RAM_BYTES[board]})"
    )
    assert ram_pct <= 75, "less than a quarter of the RAM left for the stack"
    if board == "uno":
        assert flash_pct <= 50 and ram_pct <= 50


# Interrupt vectors (ATmega328P / ATmega2560 datasheets, "Interrupt Vectors").
TIMER1_COMPA = {"uno": "__vector_11", "mega": "__vector_17"}
TWI = {"uno": "__vector_24", "mega": "__vector_39"}


def defined_symbols(elf) -> set[str]:
    nm = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True)
    return {f[2] for f in map(str.split, nm.stdout.splitlines()) if len(f) == 3 and f[1] != "W"}


@pytest.mark.parametrize("board", BOARDS)
def test_each_backend_carries_only_its_own_hardware(avr_builds, board):
    pins = defined_symbols(avr_builds / f"{board}-pins" / "stewart_servo.elf")
    pca = defined_symbols(avr_builds / f"{board}-pca9685" / "stewart_servo.elf")
    assert TIMER1_COMPA[board] in pins and "Wire" not in pins and TWI[board] not in pins
    assert {"Wire", TWI[board]} <= pca and TIMER1_COMPA[board] not in pca
