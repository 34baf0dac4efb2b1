"""Find the radar board's serial ports by USB VID:PID, and open ports by URL with clear errors.

Two USB bridges carry the IWR6843's two UARTs (docs/design.md §2):

- standalone IWR6843ISK: Silicon Labs CP2105, ``10c4:ea70``, two ports. Its "Enhanced" port
  (USB interface 0) is the CLI / ROM-bootloader UART at 115200 baud, its "Standard" port
  (interface 1) the data UART (921600 baud by default);
- MMWAVEICBOOST carrier: TI XDS110, ``0451:bef3``, two CDC-ACM ports: "Application/User UART"
  (``/dev/ttyACM0``, CLI) and "Auxiliary Data Port" (``/dev/ttyACM1``, data).

How pyserial 3.5 reports them, and the rule used here (first rule that decides wins):

1. ``interface``: on Linux, the USB interface string from sysfs (``.../1-2:1.0/interface``):
   CP2105 "Enhanced Com Port" / "Standard Com Port", XDS110 "XDS110 Class Application/User UART" /
   "XDS110 Class Auxiliary Data Port". "Enhanced" or "User UART" -> CLI, "Standard" or "Auxiliary"
   -> data. (Windows reports no interface string; macOS only sometimes.)
2. The USB interface number, parsed from ``location``: for a multi-interface device pyserial's
   ``location`` is the sysfs interface name ``<bus>-<port path>:<config>.<interface>`` on Linux
   (``1-2:1.0``) and ``<port path>:x.<interface>`` on Windows. The lower interface number is the
   CLI (CP2105: 0 = Enhanced; XDS110: the User UART's interface comes before the data port's).
3. The device name, in natural order (``ttyUSB0`` < ``ttyUSB1``, ``ttyACM0`` < ``ttyACM1``): lower = CLI.

Ports are grouped into one board by (VID, PID, serial number, USB device path = ``location`` before
the ``:``). Everything takes the port list as an argument so it can be tested without hardware;
the default is ``serial.tools.list_ports.comports()``.
"""
from __future__ import annotations

import errno
import os
import re
from dataclasses import dataclass, field

from .errors import DeviceNotFound, OpenFailed

__all__ = ["BRIDGES", "BoardPorts", "list_boards", "find_board_ports", "describe_ports", "open_serial"]

#: (VID, PID) -> bridge name
BRIDGES: dict[tuple[int, int], str] = {(0x10C4, 0xEA70): "CP2105", (0x0451, 0xBEF3): "XDS110"}

_CLI_WORDS = ("enhanced", "user uart", "application")
_DATA_WORDS = ("standard", "auxiliary", "data port")


@dataclass(frozen=True)
class BoardPorts:
    """The two UARTs of one radar board."""

    bridge: str                      # "CP2105" or "XDS110"
    cli: str | None                  # CLI / ROM bootloader port (115200 baud)
    data: str | None                 # data port (921600 baud by default)
    serial_number: str | None = None
    usb_path: str | None = None
    rule: str = ""                   # which rule told CLI from data ("interface name", ...)
    ports: tuple = field(default=(), compare=False, repr=False)

    def describe(self) -> str:
        sn = f" S/N {self.serial_number}" if self.serial_number else ""
        return f"{self.bridge}{sn}: CLI {self.cli or '?'}, data {self.data or '?'} (by {self.rule})"


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _interface_number(location: str | None) -> int | None:
    if not location:
        return None
    m = re.search(r":[^:.]*\.(\d+)$", location)
    return int(m.group(1)) if m else None


def _usb_path(location: str | None) -> str | None:
    return location.split(":", 1)[0] if location else None


def _role_by_name(interface: str | None) -> str | None:
    if not interface:
        return None
    s = interface.lower()
    if any(w in s for w in _CLI_WORDS):
        return "cli"
    if any(w in s for w in _DATA_WORDS):
        return "data"
    return None


def _comports():
    from serial.tools import list_ports

    return list(list_ports.comports())


def _assign(group: list) -> tuple[str | None, str | None, str]:
    """Decide which port of one board is the CLI and which the data port."""
    roles = {p.device: _role_by_name(getattr(p, "interface", None)) for p in group}
    cli = [d for d, r in roles.items() if r == "cli"]
    data = [d for d, r in roles.items() if r == "data"]
    if len(cli) <= 1 and len(data) <= 1 and (cli or data):
        rest = [d for d, r in roles.items() if r is None]
        c = cli[0] if cli else (rest[0] if len(rest) == 1 and len(group) == 2 else None)
        d = data[0] if data else (rest[0] if len(rest) == 1 and len(group) == 2 else None)
        return c, d, "interface name"
    nums = {p.device: _interface_number(getattr(p, "location", None)) for p in group}
    if len(group) >= 2 and all(n is not None for n in nums.values()) and len(set(nums.values())) == len(group):
        ordered = sorted(group, key=lambda p: nums[p.device])
        return ordered[0].device, ordered[1].device, "interface number"
    ordered = sorted(group, key=lambda p: _natural_key(p.device))
    if len(ordered) == 1:
        return ordered[0].device, None, "only port"
    return ordered[0].device, ordered[1].device, "device name order"


def list_boards(ports=None) -> list[BoardPorts]:
    """All radar boards among ``ports`` (default: the ports pyserial lists), one entry per USB device."""
    ports = _comports() if ports is None else list(ports)
    groups: dict[tuple, list] = {}
    for p in ports:
        key = (getattr(p, "vid", None), getattr(p, "pid", None))
        if key not in BRIDGES:
            continue
        gk = key + (getattr(p, "serial_number", None), _usb_path(getattr(p, "location", None)))
        groups.setdefault(gk, []).append(p)
    boards = []
    for (vid, pid, sn, path), group in sorted(groups.items(), key=lambda kv: _natural_key(min(p.device for p in kv[1]))):
        cli, data, rule = _assign(group)
        boards.append(BoardPorts(BRIDGES[(vid, pid)], cli, data, sn, path, rule, tuple(group)))
    return boards


def describe_ports(ports=None) -> str:
    """One line per serial port present, for error messages ("what IS there")."""
    ports = _comports() if ports is None else list(ports)
    if not ports:
        return "no serial ports at all (is the USB cable a data cable? see `dmesg | tail` after plugging in)"
    lines = []
    for p in sorted(ports, key=lambda p: _natural_key(p.device)):
        vid, pid = getattr(p, "vid", None), getattr(p, "pid", None)
        ids = f"{vid:04x}:{pid:04x}" if vid is not None and pid is not None else "no USB id"
        extra = ", ".join(str(x) for x in (getattr(p, "description", None), getattr(p, "interface", None),
                                           getattr(p, "location", None)) if x and x != "n/a")
        lines.append(f"  {p.device} ({ids}{', ' + extra if extra else ''})")
    return "serial ports present:\n" + "\n".join(lines)


def find_board_ports(ports=None, *, serial_number: str | None = None) -> BoardPorts:
    """The one radar board plugged in; ``DeviceNotFound`` (listing what is there) for none or several."""
    ports = _comports() if ports is None else list(ports)
    boards = list_boards(ports)
    if serial_number is not None:
        boards = [b for b in boards if b.serial_number == serial_number]
    looked_for = ", ".join(f"{name} {v:04x}:{p:04x}" for (v, p), name in BRIDGES.items())
    if not boards:
        sn = f" with serial number {serial_number}" if serial_number else ""
        raise DeviceNotFound(f"no IWR6843 board{sn} found (looked for USB bridges {looked_for}); "
                             f"{describe_ports(ports)}\nplug the board in, or name the port with --port")
    if len(boards) > 1:
        raise DeviceNotFound(f"{len(boards)} radar boards found, choose one with --port:\n"
                             + "\n".join("  " + b.describe() for b in boards))
    return boards[0]


def _is_device_path(url: str) -> bool:
    return "://" not in url


_BUSY = {errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK}


def open_serial(url: str, *, baudrate: int = 115200, timeout: float | None = 0.05, ports=None, **kwargs):
    """Open a serial port by path or pyserial URL (``/dev/ttyUSB0``, ``COM3``, ``socket://h:p``,
    ``rfc2217://h:p``, ``loop://``, ``spy://...``) at 8N1, no flow control.

    Errors: ``DeviceNotFound`` (no such port; lists the ports present), ``OpenFailed`` (busy,
    permission denied, or refused), ``ValueError`` (unknown URL scheme or bad setting).
    Local device paths are opened exclusively (POSIX), so a second program on the port is reported
    as busy instead of two programs reading interleaved bytes.
    """
    import serial

    if _is_device_path(url) and os.name == "posix":
        kwargs.setdefault("exclusive", True)
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, bytesize=8, parity="N",
                                     stopbits=1, xonxoff=False, rtscts=False, **kwargs)
    except serial.SerialException as exc:
        code = getattr(exc, "errno", None)
        text = str(exc)
        if code == errno.ENOENT or "No such file" in text or "could not find port" in text.lower():
            raise DeviceNotFound(f"{url} does not exist; {describe_ports(ports)}") from exc
        if code in (errno.EACCES, errno.EPERM) or "Permission denied" in text:
            raise OpenFailed(f"permission denied opening {url}: add your user to the 'dialout' group "
                             f"(sudo usermod -aG dialout $USER, then log out and back in; 'uucp' on Arch)") from exc
        if code in _BUSY or "busy" in text.lower() or "exclusively lock" in text:
            raise OpenFailed(f"{url} is busy: another program has it open (UniFlash, a serial terminal, "
                             f"ModemManager, another fusegrasp); close it and retry") from exc
        raise OpenFailed(f"could not open {url}: {text}") from exc
    except ValueError as exc:
        if "protocol" in str(exc) and "not known" in str(exc):
            raise ValueError(f"{exc}; valid ports: a device path (/dev/ttyUSB0, COM3) or a URL "
                             "socket://, rfc2217://, loop://, spy://, hwgrep://") from None
        raise
