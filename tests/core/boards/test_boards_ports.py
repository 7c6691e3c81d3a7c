"""Port discovery and re-enumeration, with the system's port list faked (real ListPortInfo
records, as pyserial builds them on each platform)."""

from __future__ import annotations

import pytest
from serial.tools import list_ports
from serial.tools.list_ports_common import ListPortInfo

from stewart_gui.core.boards import ports


def usb_port(device, vid, pid, serial_number=None, location="1-1:1.0", description="USB"):
    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid, info.serial_number, info.location = vid, pid, serial_number, location
    info.description = description
    return info


@pytest.fixture
def system_ports(monkeypatch):
    current: list[ListPortInfo] = []
    monkeypatch.setattr(list_ports, "comports", lambda *a, **k: list(current))
    return current


def test_likely_boards_are_marked_and_listed_first(system_ports):
    system_ports += [
        ListPortInfo("/dev/ttyS0", skip_link_detection=True),
        usb_port("/dev/ttyUSB0", 0x1A86, 0x7523),
        usb_port("/dev/ttyACM1", 0x1FFB, 0x0089),
        usb_port("/dev/ttyACM0", 0x2341, 0x0043, "95530343"),
        usb_port("/dev/ttyUSB1", 0x0403, 0x6001),
        usb_port("/dev/ttyUSB2", 0x10C4, 0xEA60),
    ]
    found = ports.list_serial_ports()
    assert [p.device for p in found][-1] == "/dev/ttyS0"  # unknown last
    by_dev = {p.device: p for p in found}
    assert by_dev["/dev/ttyACM0"].likely == "Arduino Uno"
    assert by_dev["/dev/ttyACM0"].suggested_kind == "firmware"
    assert by_dev["/dev/ttyACM1"].likely == "Pololu Micro Maestro 6"
    assert by_dev["/dev/ttyACM1"].suggested_kind == "maestro"
    assert by_dev["/dev/ttyUSB0"].likely == "CH340 USB-serial (CH340)"
    assert by_dev["/dev/ttyUSB1"].likely.startswith("FTDI")
    assert by_dev["/dev/ttyUSB2"].likely.startswith("CP210x")
    assert by_dev["/dev/ttyACM0"].usb_id == "2341:0043"
    assert by_dev["/dev/ttyS0"].likely == "" and by_dev["/dev/ttyS0"].usb_id == ""
    assert len(ports.list_serial_ports(only_likely=True)) == 5


def test_same_device_found_under_a_new_name_by_serial_number(system_ports):
    system_ports.append(usb_port("/dev/ttyACM0", 0x2341, 0x0043, "95530343"))
    identity = ports.identify("/dev/ttyACM0")
    assert identity == ports.PortIdentity(0x2341, 0x0043, "95530343", "1-1:1.0")
    system_ports.clear()  # unplugged
    assert ports.find_device(identity, "/dev/ttyACM0") is None
    # Back, as ttyACM1, next to another Uno with a different serial number.
    system_ports += [
        usb_port("/dev/ttyACM0", 0x2341, 0x0043, "11111111", "1-2:1.0"),
        usb_port("/dev/ttyACM1", 0x2341, 0x0043, "95530343", "1-1:1.0"),
    ]
    assert ports.find_device(identity, "/dev/ttyACM0") == "/dev/ttyACM1"


def test_without_serial_number_the_usb_location_decides(system_ports):
    # CH340 adapters have no serial number: the same USB socket is the same board.
    system_ports.append(usb_port("COM3", 0x1A86, 0x7523, None, "1-1.2"))
    identity = ports.identify("COM3")
    system_ports[:] = [
        usb_port("COM4", 0x1A86, 0x7523, None, "1-1.3"),
        usb_port("COM5", 0x1A86, 0x7523, None, "1-1.2"),
    ]
    assert ports.find_device(identity, "COM3") == "COM5"


def test_ports_without_usb_identity_come_back_by_name(system_ports, tmp_path):
    assert ports.identify("loop://") is None
    assert ports.find_device(None, "loop://") == "loop://"
    link = tmp_path / "ttyVIRTUAL"
    assert ports.find_device(None, str(link)) is None
    link.write_text("")
    assert ports.find_device(None, str(link)) == str(link)
    system_ports.append(ListPortInfo("COM1", skip_link_detection=True))
    assert ports.find_device(None, "COM1") == "COM1"  # listed, though no such path


def test_maestro_ttl_port_is_not_suggested(system_ports):
    system_ports += [
        usb_port(
            "/dev/ttyACM0",
            0x1FFB,
            0x0089,
            "00123456",
            "1-1:1.0",
            "Pololu Micro Maestro 6-Servo Controller Command Port",
        ),
        usb_port(
            "/dev/ttyACM1",
            0x1FFB,
            0x0089,
            "00123456",
            "1-1:1.2",
            "Pololu Micro Maestro 6-Servo Controller TTL Port",
        ),
    ]
    command, ttl = ports.list_serial_ports()
    assert command.suggested_kind == "maestro"
    assert ttl.suggested_kind == "" and "use its Command Port" in ttl.likely
