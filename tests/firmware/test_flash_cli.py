"""`stewart-gui flash`: the avrdude command it runs, and the HELLO check afterwards against the
real firmware on the emulated Uno. (avrdude itself cannot talk to simavr, which has no
bootloader; a stand-in script records what it was asked to do.)"""

from __future__ import annotations

import stat

from tests.firmware.emulated import EmulatedUno


def stand_in_avrdude(tmp_path, exit_status: int = 0):
    args_file = tmp_path / "avrdude-args"
    script = tmp_path / "avrdude"
    script.write_text(f'#!/bin/sh\necho "$@" > "{args_file}"\nexit {exit_status}\n')
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return script, args_file


def test_flash_runs_avrdude_for_the_board_then_checks_hello(avr_builds, stewart_sim, tmp_path, cli):
    uno = EmulatedUno(stewart_sim, avr_builds / "uno-pins" / "stewart_servo.elf", tmp_path / "log")
    try:
        avrdude, args_file = stand_in_avrdude(tmp_path)
        result = cli(
            "flash",
            "--port",
            uno.pts,
            "--board",
            "uno",
            "--backend",
            "pins",
            "--avrdude",
            str(avrdude),
        )
    finally:
        uno.stop()
    assert result.returncode == 0, result.stdout + result.stderr
    hex_file = avr_builds / "uno-pins" / "stewart_servo.hex"
    assert args_file.read_text().split() == [
        "-p",
        "atmega328p",
        "-c",
        "arduino",
        "-P",
        uno.pts,
        "-b",
        "115200",
        "-D",
        "-U",
        f"flash:w:{hex_file}:i",
    ]
    assert f"{uno.pts}: stewart-servo 2.0 answers (protocol 2" in result.stdout


def test_flash_a_mega_uses_its_bootloaders_protocol(avr_builds, tmp_path, cli):
    avrdude, args_file = stand_in_avrdude(tmp_path, exit_status=1)
    result = cli("flash", "--port", "/dev/null", "--board", "mega", "--avrdude", str(avrdude))
    assert result.returncode == 1 and "avrdude failed" in result.stdout
    args = args_file.read_text().split()
    assert args[:4] == ["-p", "atmega2560", "-c", "wiring"]
    assert args[-1].endswith("mega-pca9685/stewart_servo.hex:i")


def test_flash_without_avrdude_says_how_to_get_it(tmp_path, cli):
    result = cli("flash", "--port", "/dev/null", "--avrdude", str(tmp_path / "no-avrdude"))
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "avrdude is not installed" in result.stderr and "Arduino IDE" in result.stderr
