"""`stewart-gui ports`, in process with the system's port list faked, and as a subprocess."""

from __future__ import annotations

import argparse
import json

from serial.tools import list_ports
from serial.tools.list_ports_common import ListPortInfo

from stewart_gui.commands import ports as ports_command


def fake_port(device, vid=None, pid=None, description="n/a"):
    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid, info.description = vid, pid, description
    return info


def test_ports_table_marks_likely_boards(monkeypatch, capsys):
    monkeypatch.setattr(
        list_ports,
        "comports",
        lambda *a, **k: [
            fake_port("/dev/ttyS0"),
            fake_port("/dev/ttyACM0", 0x2341, 0x0043, "Arduino Uno"),
        ],
    )
    assert ports_command.run(argparse.Namespace(likely=False, json=False)) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["PORT", "USB", "ID"]
    assert lines[1].split()[:5] == ["/dev/ttyACM0", "2341:0043", "Arduino", "Uno", "firmware"]
    assert lines[2].startswith("/dev/ttyS0")
    assert ports_command.run(argparse.Namespace(likely=True, json=True)) == 0
    (only,) = json.loads(capsys.readouterr().out)
    assert only["device"] == "/dev/ttyACM0" and only["usb_id"] == "2341:0043"


def test_no_ports_says_what_to_do(monkeypatch, capsys):
    monkeypatch.setattr(list_ports, "comports", lambda *a, **k: [])
    assert ports_command.run(argparse.Namespace(likely=True, json=False)) == 0
    assert "no serial ports found" in capsys.readouterr().out


def test_ports_runs_from_the_cli(cli):
    result = cli("ports", "--json")
    assert result.returncode == 0, result.stderr
    assert isinstance(json.loads(result.stdout), list)
