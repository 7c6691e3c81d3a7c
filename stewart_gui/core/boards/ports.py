"""Serial port discovery: what is plugged in, which ports look like servo boards, and finding
the same device again after it was unplugged (it may come back under another name)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from serial.tools import list_ports

# USB vendor id -> (maker, {product id: model}); an empty model map matches any product.
_KNOWN_USB: dict[int, tuple[str, dict[int, str]]] = {
    0x2341: (
        "Arduino",
        {
            0x0043: "Uno",
            0x0001: "Uno",
            0x0042: "Mega 2560",
            0x0010: "Mega 2560",
            0x8036: "Leonardo",
            0x0036: "Leonardo",
            0x0058: "Nano Every",
        },
    ),
    0x2A03: ("Arduino", {}),  # arduino.org boards
    0x1A86: ("CH340 USB-serial", {0x7523: "CH340", 0x5523: "CH341"}),
    0x0403: ("FTDI USB-serial", {0x6001: "FT232R", 0x6015: "FT231X"}),
    0x10C4: ("CP210x USB-serial", {0xEA60: "CP2102"}),
    0x1FFB: (
        "Pololu",
        {
            0x0089: "Micro Maestro 6",
            0x008A: "Mini Maestro 12",
            0x008B: "Mini Maestro 18",
            0x008C: "Mini Maestro 24",
        },
    ),
}
# What each maker usually means for us: which driver to try first.
_SUGGESTED_KIND = {"Pololu": "maestro", "FTDI USB-serial": "ssc32"}


@dataclass(frozen=True)
class PortInfo:
    """One serial port as the system lists it, with our guess of what is behind it."""

    device: str
    description: str = ""
    vid: int | None = None
    pid: int | None = None
    serial_number: str | None = None
    location: str | None = None
    likely: str = ""  # e.g. "Arduino Uno", "CH340 USB-serial (CH340)"; "" if unknown
    suggested_kind: str = ""  # "firmware", "maestro", "ssc32" or ""

    @property
    def usb_id(self) -> str:
        return f"{self.vid:04x}:{self.pid:04x}" if self.vid is not None else ""


@dataclass(frozen=True)
class PortIdentity:
    """What stays the same when a USB device is re-plugged (its name may not)."""

    vid: int | None
    pid: int | None
    serial_number: str | None
    location: str | None


def describe_usb(vid: int | None, pid: int | None) -> tuple[str, str]:
    """``(likely, suggested_kind)`` for a USB vendor/product id; ``("", "")`` if unknown."""
    if vid is None or vid not in _KNOWN_USB:
        return "", ""
    maker, models = _KNOWN_USB[vid]
    model = models.get(pid) if pid is not None else None
    likely = (
        maker
        if model is None
        else (f"{maker} {model}" if maker in ("Arduino", "Pololu") else f"{maker} ({model})")
    )
    return likely, _SUGGESTED_KIND.get(maker, "firmware")


def _from_system(p) -> PortInfo:
    likely, kind = describe_usb(p.vid, p.pid)
    if likely.startswith("Pololu") and "TTL" in (p.description or ""):
        # A Maestro shows two ports; commands go to the Command Port, not the TTL one.
        likely, kind = likely + " TTL port (use its Command Port)", ""
    return PortInfo(
        device=p.device,
        description=p.description or "",
        vid=p.vid,
        pid=p.pid,
        serial_number=p.serial_number,
        location=p.location,
        likely=likely,
        suggested_kind=kind,
    )


def list_serial_ports(only_likely: bool = False) -> list[PortInfo]:
    """Every serial port the system lists (likely boards first), via serial.tools.list_ports."""
    found = [_from_system(p) for p in list_ports.comports()]
    if only_likely:
        found = [p for p in found if p.likely]
    return sorted(found, key=lambda p: (not p.likely, p.device))


def identify(port: str) -> PortIdentity | None:
    """The USB identity of ``port`` (a device name or a symlink to one), None if it has none
    (pyserial URLs, ptys, built-in UARTs)."""
    real = os.path.realpath(port) if "://" not in port else port
    for p in list_ports.comports():
        if p.device in (port, real) and p.vid is not None:
            return PortIdentity(p.vid, p.pid, p.serial_number, p.location)
    return None


def find_device(identity: PortIdentity | None, last_name: str) -> str | None:
    """Where the device is now: the port with the same USB serial number (or the same vid:pid
    on the same USB location); without a USB identity, ``last_name`` if it still exists.
    None if it is not there (yet)."""
    if identity is None:
        listed = any(p.device == last_name for p in list_ports.comports())  # COM3 has no path
        if "://" in last_name or os.path.exists(last_name) or listed:
            return last_name
        return None
    candidates = [
        p for p in list_ports.comports() if p.vid == identity.vid and p.pid == identity.pid
    ]
    if identity.serial_number:
        for p in candidates:
            if p.serial_number == identity.serial_number:
                return p.device
        return None
    for p in candidates:
        if identity.location and p.location == identity.location:
            return p.device
    return candidates[0].device if len(candidates) == 1 else None


#: pyserial URL schemes a port setting may use: the loopback and network links. Not ``spy://``
#: (it writes a log to any file named in the URL), ``alt://``, ``hwgrep://`` or ``cp2110://``.
ALLOWED_URL_SCHEMES = ("loop", "socket", "rfc2217")
MAX_PORT_LENGTH = 256


def check_port(port: str) -> str:
    """``port`` if it is a device name (``/dev/ttyACM0``, ``COM3``) or a URL with one of
    :data:`ALLOWED_URL_SCHEMES`; ValueError saying why otherwise.

    For ports that come from settings or a user: they go to pyserial's URL handlers, some of
    which open or write files.
    """
    if not isinstance(port, str) or not port.strip():
        raise ValueError(f"a port must be a device name or a URL, not {port!r}")
    if len(port) > MAX_PORT_LENGTH or any(ord(c) < 32 or ord(c) == 127 for c in port):
        raise ValueError(f"port {port[:40]!r}... is not a device name")
    if "://" in port:
        scheme = port.split("://", 1)[0].lower()
        if scheme not in ALLOWED_URL_SCHEMES:
            allowed = ", ".join(f"{s}://" for s in ALLOWED_URL_SCHEMES)
            raise ValueError(f"port URL scheme {scheme}:// is not allowed (allowed: {allowed})")
    elif "?" in port or "&" in port:
        raise ValueError(f"port {port!r} is not a device name")
    return port
