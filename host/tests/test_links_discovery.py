"""Port discovery by USB VID:PID (port lists injected) and open_serial's errors."""
import errno

import pytest
import serial
from serial.tools.list_ports_common import ListPortInfo

from fusegrasp.links import DeviceNotFound, LinkError, LinkIOError, LinkTimeout, OpenFailed
from fusegrasp.links import discovery as D


def port(device, vid=None, pid=None, *, interface=None, location=None, serial_number=None, description=None):
    """A real pyserial ListPortInfo, filled in the way list_ports_linux fills it."""
    p = ListPortInfo(device, skip_link_detection=True)
    p.vid, p.pid, p.interface, p.location, p.serial_number = vid, pid, interface, location, serial_number
    if description:
        p.description = description
    return p


CP = (0x10C4, 0xEA70)
XDS = (0x0451, 0xBEF3)


def cp2105_linux(a="/dev/ttyUSB0", b="/dev/ttyUSB1", sn="00B0A1F2", path="1-2"):
    return [port(a, *CP, interface="Enhanced Com Port", location=f"{path}:1.0", serial_number=sn),
            port(b, *CP, interface="Standard Com Port", location=f"{path}:1.1", serial_number=sn)]


def test_cp2105_by_interface_name():
    b = D.find_board_ports(cp2105_linux())
    assert (b.bridge, b.cli, b.data, b.rule) == ("CP2105", "/dev/ttyUSB0", "/dev/ttyUSB1", "interface name")


def test_interface_name_beats_device_order():
    ports = [port("/dev/ttyUSB3", *CP, interface="Enhanced Com Port", location="1-4:1.0"),
             port("/dev/ttyUSB2", *CP, interface="Standard Com Port", location="1-4:1.1")]
    b = D.find_board_ports(ports)
    assert (b.cli, b.data) == ("/dev/ttyUSB3", "/dev/ttyUSB2")


def test_cp2105_by_interface_number_without_names():
    ports = [port("/dev/ttyUSB7", *CP, location="3-1.2:1.1"), port("/dev/ttyUSB8", *CP, location="3-1.2:1.0")]
    b = D.find_board_ports(ports)
    assert (b.cli, b.data, b.rule) == ("/dev/ttyUSB8", "/dev/ttyUSB7", "interface number")


def test_windows_style_locations():
    ports = [port("COM10", *CP, location="1-2:x.1"), port("COM9", *CP, location="1-2:x.0")]
    b = D.find_board_ports(ports)
    assert (b.cli, b.data) == ("COM9", "COM10")


def test_xds110_names_and_fallback_to_natural_device_order():
    ports = [port("/dev/ttyACM0", *XDS, interface="XDS110 Class Application/User UART", location="1-3:1.0"),
             port("/dev/ttyACM1", *XDS, interface="XDS110 Class Auxiliary Data Port", location="1-3:1.3")]
    b = D.find_board_ports(ports)
    assert (b.bridge, b.cli, b.data) == ("XDS110", "/dev/ttyACM0", "/dev/ttyACM1")
    bare = [port("/dev/ttyACM10", *XDS), port("/dev/ttyACM9", *XDS)]
    b = D.find_board_ports(bare)
    assert (b.cli, b.data, b.rule) == ("/dev/ttyACM9", "/dev/ttyACM10", "device name order")


def test_one_name_known_the_other_not():
    ports = [port("/dev/ttyUSB0", *CP, interface="Enhanced Com Port"), port("/dev/ttyUSB1", *CP, interface="?")]
    b = D.find_board_ports(ports)
    assert (b.cli, b.data) == ("/dev/ttyUSB0", "/dev/ttyUSB1")


def test_nothing_plugged_in_lists_what_is_there():
    others = [port("/dev/ttyS0"), port("/dev/ttyUSB0", 0x0403, 0x6001, description="FT232R USB UART")]
    with pytest.raises(DeviceNotFound) as e:
        D.find_board_ports(others)
    msg = str(e.value)
    assert "10c4:ea70" in msg and "0451:bef3" in msg
    assert "/dev/ttyUSB0 (0403:6001, FT232R USB UART" in msg and "/dev/ttyS0 (no USB id" in msg
    with pytest.raises(DeviceNotFound, match="no serial ports at all"):
        D.find_board_ports([])


def test_two_boards_need_a_choice_or_a_serial_number():
    ports = cp2105_linux() + cp2105_linux("/dev/ttyUSB2", "/dev/ttyUSB3", sn="XYZ", path="1-5")
    assert len(D.list_boards(ports)) == 2
    with pytest.raises(DeviceNotFound, match="2 radar boards found"):
        D.find_board_ports(ports)
    b = D.find_board_ports(ports, serial_number="XYZ")
    assert (b.cli, b.data) == ("/dev/ttyUSB2", "/dev/ttyUSB3")


def test_default_uses_pyserial_list(monkeypatch):
    monkeypatch.setattr(D, "_comports", lambda: cp2105_linux())
    assert D.find_board_ports().cli == "/dev/ttyUSB0"


def test_error_hierarchy():
    for cls in (DeviceNotFound, OpenFailed, LinkIOError, LinkTimeout):
        assert issubclass(cls, LinkError)
    assert issubclass(LinkTimeout, TimeoutError)
    assert not issubclass(DeviceNotFound, ValueError)


def test_open_missing_device_lists_ports(tmp_path):
    with pytest.raises(DeviceNotFound, match="does not exist") as e:
        D.open_serial(str(tmp_path / "ttyNOPE"), ports=[port("/dev/ttyS0")])
    assert "/dev/ttyS0" in str(e.value)


@pytest.mark.parametrize("code, text, match", [
    (errno.EACCES, "could not open port /dev/ttyUSB0: [Errno 13] Permission denied", "dialout"),
    (errno.EBUSY, "could not open port /dev/ttyUSB0: [Errno 16] Device or resource busy", "busy"),
    (errno.EWOULDBLOCK, "Could not exclusively lock port /dev/ttyUSB0", "busy"),
    (errno.EIO, "could not open port /dev/ttyUSB0: [Errno 5] Input/output error", "could not open"),
])
def test_open_errors_are_explained(monkeypatch, code, text, match):
    def fail(*a, **k):
        raise serial.SerialException(code, text)
    monkeypatch.setattr(serial, "serial_for_url", fail)
    with pytest.raises(OpenFailed, match=match):
        D.open_serial("/dev/ttyUSB0", ports=[])


def test_open_by_url_and_unknown_scheme():
    s = D.open_serial("loop://")
    try:
        s.write(b"abc")
        assert s.read(3) == b"abc" and s.baudrate == 115200
    finally:
        s.close()
    with pytest.raises(ValueError, match="rfc2217://"):
        D.open_serial("nope://x")
