"""The emulated arm's CAN bus: by default a ``tcp_hub`` on 127.0.0.1 that other processes join through
the arm link (``tcp_hub:127.0.0.1:PORT``); a bus other hosts could reach only when asked for, with a warning."""
from __future__ import annotations

import json
import logging
import os
import socket
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from fusegrasp.cli import build_parser, main
from fusegrasp.config import default_config
from fusegrasp.links.arm import open_arm
from fusegrasp.emulate.canhub import CanHub
from fusegrasp.emulate.emulator import Emulator, ScanPlan

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}

CHILD = textwrap.dedent("""
    import json, sys
    from fusegrasp.links.arm import open_arm

    with open_arm(sys.argv[1]) as arm:               # the host's arm link, in a process of its own
        start = list(arm.latest(5.0).xyz_m)
        arm.move_to([start[0] + 0.02, start[1], start[2]], timeout_s=10.0)
        print(json.dumps({"start": start, "end": list(arm.latest(5.0).xyz_m)}))
""")


def _listeners(port: int) -> set[str]:
    """Local addresses of the sockets listening on TCP ``port`` (Linux /proc)."""
    found = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            rows = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:          # 0A: LISTEN
                raw = bytes.fromhex(addr)
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))   # host-order words
                found.add(socket.inet_ntop(socket.AF_INET if width == 8 else socket.AF_INET6, words))
    return found


def _own_addresses() -> set[str]:
    """This host's non-loopback addresses (the one a route out would use, and its name's)."""
    out = set()
    for target in ("192.0.2.1", "198.51.100.1"):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.connect((target, 9))                           # UDP connect: picks a source, sends nothing
                out.add(s.getsockname()[0])
            except OSError:
                pass
    try:
        out |= {ai[4][0] for ai in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
    except OSError:
        pass
    return {a for a in out if not a.startswith("127.") and a != "0.0.0.0"}


def test_emulate_serves_the_arm_on_loopback_to_another_process():
    args = build_parser().parse_args(["emulate"])    # what `fusegrasp emulate` picks by default
    with Emulator(ScanPlan(default_config(), None), arm_interface=args.arm_interface, arm_channel=args.arm_channel,
                  arm_allow_network=args.arm_allow_network) as emu:
        assert emu.arm_url.startswith("tcp_hub:127.0.0.1:") and emu.can_hub.host == "127.0.0.1"
        before = np.array(emu.arm.pos)
        r = subprocess.run([sys.executable, "-c", CHILD, emu.arm_url], capture_output=True, text=True, timeout=60,
                           env=ENV)
        assert r.returncode == 0, r.stderr[-2000:]
        seen = json.loads(r.stdout.strip().splitlines()[-1])
        np.testing.assert_allclose(seen["start"], before, atol=1e-3)          # its pose stream reached the child
        np.testing.assert_allclose(emu.arm.pos, before + [0.02, 0, 0], atol=1e-3)   # and the child's move the arm
        np.testing.assert_allclose(seen["end"], emu.arm.pos, atol=1e-3)


def test_fusegrasp_emulate_listens_for_the_arm_on_loopback_only():
    p = subprocess.Popen([sys.executable, "-m", "fusegrasp.cli", "emulate", "--scene", "empty", "--nx", "3",
                          "--passes", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        urls = json.loads(p.stdout.readline())
        assert urls["arm"].startswith("tcp_hub:127.0.0.1:"), urls
        port = int(urls["arm"].rsplit(":", 1)[1])
        if os.path.exists("/proc/net/tcp"):
            assert _listeners(port) == {"127.0.0.1"}
        for addr in _own_addresses():                       # from the LAN side of this host: nothing there
            with pytest.raises(OSError):
                socket.create_connection((addr, port), timeout=2).close()
        with open_arm(urls["arm"], config=default_config()) as arm:    # this process joins the other's bus
            assert np.all(np.isfinite(arm.latest(5.0).xyz_m))
    finally:
        p.terminate()
        p.wait(20)
    assert "WARNING" not in p.stderr.read()


@pytest.mark.parametrize("host", ["0.0.0.0", "", "localhost", "192.0.2.2"])
def test_the_hub_refuses_a_non_loopback_bind_unless_asked(host):
    with pytest.raises(ValueError, match="network"):
        CanHub(host)
    if host == "localhost":                         # a name: only with the opt-in (it resolves to loopback here)
        with CanHub(host, allow_network=True) as hub:
            assert hub.host == "127.0.0.1"


@pytest.mark.parametrize("argv", [["--arm-interface", "udp_multicast"], ["--arm-channel", "0.0.0.0:0"],
                                  ["--arm-interface", "socketcan", "--arm-channel", "vcan0"]])
def test_emulate_refuses_a_network_arm_bus_without_the_opt_in(argv, capsys):
    assert main(["emulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reachable from the network" in err and "--arm-allow-network" in err


def test_a_network_arm_bus_with_the_opt_in_warns(caplog):
    with caplog.at_level(logging.WARNING, logger="fusegrasp.emulate.emulator"), \
            Emulator(ScanPlan(default_config(), None), arm_interface="tcp_hub", arm_channel="0.0.0.0:0",
                     arm_allow_network=True) as emu:
        assert emu.can_hub.host == "0.0.0.0"
    assert any("reachable beyond this host" in r.getMessage() and r.levelno == logging.WARNING for r in caplog.records)


@pytest.mark.parametrize("channel", ["127.0.0.1", "127.0.0.1:x", "127.0.0.1:70000"])
def test_a_bad_hub_channel_is_one_clear_error(channel, capsys):
    assert main(["emulate", "--arm-channel", channel]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "HOST:PORT" in err and repr(channel) in err
