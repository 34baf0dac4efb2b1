"""The recorded-frame emulator: a live radar, arm and camera on loopback, from a simulation or a recording.

It plays a :class:`ScanPlan`: from a recording (:func:`plan_from_session`) or from a simulated scene,
which the simulator package makes (``fusegrasp_sim.emulation``, found through the
``fusegrasp.scene_sources`` entry points: :mod:`fusegrasp.plugins`).

* radar: the firmware's own host device program (fgdevice: its CLI, its chain) fed ADC frames — from
  the simulator's ADC path or a recording's ``/radar/adc`` — behind taps that pace the data port at the
  UART's baud rate and inject faults (:mod:`.tap`); or (``replay``) the recorded wire bytes of a
  session, byte for byte, behind the same CLI;
* arm and gripper: :class:`fusegrasp.links.arm.SimArm` and ``SimGripper`` on a python-can bus (``virtual``
  in-process, ``tcp_hub`` across the processes of this host, :mod:`.canhub`, bound to loopback; a bus other hosts can reach,
  ``udp_multicast`` or a hub on another address, only with ``arm_allow_network``). In a simulated scan it
  plays the simulator's trajectory, locked to the radar's frame clock, so each ADC frame is seen at the
  pose it was computed for;
* camera: the camera link's ``sim://`` backend (:mod:`fusegrasp.links.camera.sim`: the depth of a flat table) or a replay.

Timing: fgdevice runs in real time (one frame per frame period); replay can run as fast as the line.
"""
from __future__ import annotations

import logging
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .canhub import INTERFACE as HUB_INTERFACE
from .canhub import CanHub, TcpHubBus, is_loopback, split_channel
from .device import FgDevice
from .tap import CliTap, DataTap, Faults, frame_ticks

log = logging.getLogger(__name__)

__all__ = ["Emulator", "ScanPlan", "plan_from_session", "arm_bus", "arm_bus_exposed"]

DEFAULT_ARM_CHANNELS = {HUB_INTERFACE: "127.0.0.1:0", "udp_multicast": "239.74.163.2", "virtual": "fusegrasp-emu"}


def arm_bus_exposed(interface: str, channel: str) -> bool:
    """Whether the arm bus ``interface:channel`` can be reached from outside this host's processes.

    Only two buses stay inside: ``virtual`` (in-process) and a ``tcp_hub`` on a loopback address. Any
    other (``udp_multicast`` binds every address; ``socketcan`` is a real or shared bus; a hub on another
    address; any other python-can interface) lets whoever reaches it command the arm."""
    if interface == HUB_INTERFACE:
        return not is_loopback(split_channel(channel)[0])
    return interface != "virtual"


def arm_bus(interface: str | None, channel: str | None = None, allow_network: bool = False) -> str | None:
    """The channel the simulated arm's bus uses (``channel`` or the interface's default);
    ``ValueError`` for a bus :func:`arm_bus_exposed` calls reachable, unless ``allow_network``."""
    if not interface:
        return None
    channel = channel if channel is not None else DEFAULT_ARM_CHANNELS.get(interface, "fusegrasp-emu")
    if arm_bus_exposed(interface, channel) and not allow_network:
        raise ValueError(f"arm bus {interface}:{channel} would be reachable from the network or a shared CAN bus, "
                         f"so anything there could command the simulated arm; use {HUB_INTERFACE} on 127.0.0.1 "
                         f"(the default) or opt in with --arm-allow-network")
    return channel


@dataclass
class ScanPlan:
    """What the emulated radar and arm play: ADC frames and the arm path they were computed for."""
    cfg: object
    adc: np.ndarray | None                  # (n, n_chirps, n_rx, N, 2) int16, frame order
    position_fn: object | None = None       # t (true time, s) -> (…, 3) arm position
    radar_start_s: float = 0.0              # true time of ADC frame 0
    arm_window_s: tuple[float, float] | None = None
    wire: list[bytes] | None = None         # replay: recorded frames
    wire_times_s: np.ndarray | None = None  # replay: their recorded host times
    result: object | None = None            # the simulator's ScanResult, when simulated
    meta: dict = field(default_factory=dict)


def plan_from_session(path, *, mode: str = "adc") -> ScanPlan:
    """A recording as a plan: its ADC frames (``mode='adc'``) or its wire bytes (``'replay'``), and its poses."""
    from fusegrasp.session import open_session

    s = open_session(path)
    poses = s.poses() if "/arm/pose" in s.topics else None
    fn = None
    if poses is not None and len(poses) > 1:
        t = poses["host_time_s"] - poses["host_time_s"][0]
        xyz = poses["xyz_m"]

        def fn(tt, t=t, xyz=xyz):
            tt = np.asarray(tt, float)
            return np.stack([np.interp(tt, t, xyz[:, i]) for i in range(3)], axis=-1)
    if mode == "replay":
        msgs = s.radar_messages()
        return ScanPlan(s.config, None, fn, wire=[m.data for m in msgs],
                        wire_times_s=np.array([m.host_time_s for m in msgs]), meta={"source": str(path)})
    adc = list(s.adc_frames())
    if not adc:
        raise ValueError(f"{path} holds no /radar/adc frames to feed the device program; use mode='replay'")
    arr = np.stack([np.stack([a.adc.real, a.adc.imag], -1) for a in adc]).astype("<i2")
    t0 = adc[0].host_time_s - (poses["host_time_s"][0] if poses is not None else adc[0].host_time_s)
    return ScanPlan(s.config, arr, fn, radar_start_s=t0, meta={"source": str(path)})


class Emulator:
    """Live emulated devices. Use as a context manager; ``radar_urls`` for :func:`open_radar`."""

    def __init__(self, plan: ScanPlan, *, faults: Faults | None = None, replay: bool = False,
                 arm_interface: str | None = "virtual", arm_channel: str | None = None, arm_allow_network: bool = False,
                 arm_noise_m: float = 0.0, tick_rate_hz: int = 200_000_000, loop: bool = False,
                 workdir: str | Path | None = None, realtime: bool = True):
        self.plan = plan
        self.faults = faults or Faults()
        self.replay = replay
        self.realtime = realtime
        self.arm_interface, self.arm_noise_m = arm_interface, arm_noise_m
        self.arm_channel = arm_bus(arm_interface, arm_channel, arm_allow_network)
        self.arm_allow_network = arm_allow_network
        self.can_hub: CanHub | None = None
        self.tick_rate_hz = tick_rate_hz
        self.loop = loop
        self._tmp = tempfile.TemporaryDirectory(prefix="fgemu-") if workdir is None else None
        self.workdir = Path(workdir or self._tmp.name)
        self.device: FgDevice | None = None
        self.cli_tap: CliTap | None = None
        self.data_tap: DataTap | None = None
        self.arm = None
        self.gripper = None
        self.t_zero_mono: float | None = None   # monotonic time of the plan's true time 0
        self._radar_clock0_s: float | None = None
        self._old_devices: list[FgDevice] = []
        self.device_restarts = 0
        self._replay_thread: threading.Thread | None = None
        self._frame0 = 0                        # the data tap's count of frames at the device's start
        self.plan_source = None                 # () -> ScanPlan | None: see play_next_on_stop

    # ------------------------------------------------------------------
    @property
    def radar_urls(self) -> tuple[str, str]:
        return self.cli_tap.url, self.data_tap.url

    @property
    def radar_url(self) -> str:
        return ",".join(self.radar_urls)

    @property
    def arm_url(self) -> str:
        return f"{self.arm_interface}:{self.arm_channel}"

    def _adc_file(self) -> Path:
        p = self.workdir / "adc_iq.bin"
        if self.plan.adc is not None and not p.exists():
            np.ascontiguousarray(self.plan.adc, dtype="<i2").tofile(p)
        elif self.plan.adc is None:
            p.write_bytes(b"")
        return p

    def _start_device(self) -> FgDevice:
        return FgDevice(self._adc_file(), tick_rate_hz=self.tick_rate_hz, loop=self.loop).start()

    def start(self) -> "Emulator":
        if self.arm_interface == HUB_INTERFACE:       # first: a channel it cannot bind leaves nothing running
            self.can_hub = CanHub(*split_channel(self.arm_channel), allow_network=self.arm_allow_network).start()
            self.arm_channel = self.can_hub.channel
        self.device = self._start_device()
        baud = int(self.plan.cfg.link.data_baud)
        self.data_tap = DataTap(None if self.replay else self.device.data_addr, baud=baud, faults=self.faults,
                                on_frame=self._on_frame)
        self.cli_tap = CliTap(self.device.cli_addr, on_line=self._on_cli_line, data_tap=self.data_tap)
        if self.arm_interface:
            import can

            if arm_bus_exposed(self.arm_interface, self.arm_channel):
                log.warning("simulated arm on %s: reachable beyond this host's processes, anything there can "
                            "command it", self.arm_url)

            from fusegrasp.links.arm import SimArm, SimGripper

            def bus():      # one bus object a controller: each sees the others' frames, as on a real bus
                if self.arm_interface == HUB_INTERFACE:
                    return TcpHubBus(self.arm_channel)
                return can.Bus(interface=self.arm_interface, channel=self.arm_channel,
                               **({"receive_own_messages": False} if self.arm_interface == "virtual" else {}))

            d = self.plan.position_fn
            start = tuple(d(np.array([0.0]))[0]) if d is not None else (0.0, 0.0, float(self.plan.cfg.scan.z0_m))
            self.arm = SimArm(bus(), self.plan.cfg.workspace, start_xyz=start,
                              position_noise_m=self.arm_noise_m).start()
            self.gripper = SimGripper(bus(), self.plan.cfg.gripper).start()
        return self

    # ------------------------------------------------------------------ clock lock
    def _on_frame(self, k: int, t_arrival: float, wire: bytes) -> None:
        """Lock the arm's script to the radar: frame k's ADC was computed for true time start + k·period."""
        if self.replay or self.plan.position_fn is None or self.arm is None:
            return
        k -= self._frame0                   # frames of this device program
        tt = frame_ticks(wire)
        if tt is None:
            return
        ticks, rate = tt
        clock0 = self.device.clock0_s if self.device is not None else None
        if k == 0 and clock0 is not None:
            # fgdevice's ticks are CLOCK_MONOTONIC (time.monotonic here) since clock0: frame 0 started at
            # clock0 + ticks/rate exactly. The wire's 64-bit count was extended from the 32-bit counter at its
            # first frame, so it may lack whole wraps: take the count that puts the start just before arrival.
            wrap = 2.0 ** 32 / rate
            w = max(0, int(np.floor((t_arrival - clock0 - ticks / rate) / wrap)))
            self._radar_clock0_s = clock0 + w * wrap
            frame0_mono = self._radar_clock0_s + ticks / rate
            self.t_zero_mono = frame0_mono - self.plan.radar_start_s
            self.arm.follow(self.plan.position_fn, self.t_zero_mono, self.plan.arm_window_s)
            log.info("arm locked to radar frame 0 at %.6f (device clock, %.2f ms before it arrived)", frame0_mono,
                     1e3 * (t_arrival - frame0_mono))
            return
        if k == 0 and clock0 is None:       # fgdevice prints its clock zero when it starts; without it no lock
            log.error("the device program reported no clock zero: the simulated arm does not follow the scan")

    @property
    def frames_skipped(self) -> int:
        """Frames the device program lost because this host fell behind (it reports them on stderr;
        their frame numbers are skipped with them, so the recorder counts them as missing)."""
        import re

        total = 0
        for dev in [*self._old_devices, self.device]:
            if dev is None:
                continue
            counts = [int(m.group(1)) for ln in dev.stderr_lines if (m := re.search(r"\((\d+) in all\)", ln))]
            total += counts[-1] if counts else 0
        return total

    def arm_lateness_s(self, q: float = 0.5) -> float:
        """Quantile ``q`` of how late the simulated arm sent its samples after their servo ticks: a loaded
        host makes the emulated stream itself late, which no clock model can tell from an offset."""
        late = self.arm.lateness_s if self.arm is not None else []
        return float(np.quantile(late, q)) if late else 0.0

    def reference_clocks(self) -> dict | None:
        """The emulated devices' true clocks on this host's monotonic clock (what a recording's clock fits
        estimate from receive times): radar host time = ``radar_clock0_s + ticks / tick_rate``; arm host time
        = ``arm_epoch_s + (arm_time − arm_offset_s) / (1 + arm_drift)`` (arm time unwrapped as decoded).
        None before the radar was locked through its reported clock zero."""
        if self._radar_clock0_s is None or self.arm is None:
            return None
        return {"radar_clock0_s": self._radar_clock0_s, "arm_epoch_s": self.arm.epoch,
                "arm_offset_s": self.arm.clock_offset_s, "arm_drift": self.arm.drift}

    def play(self, plan: ScanPlan) -> None:
        """Play another scan plan from now on (the table changed): a fresh device program fed its ADC
        frames behind the same ports, the arm locked to its frame 0 when it streams."""
        if self.replay:
            raise ValueError("a replaying emulator plays its recording; play() takes simulated plans")
        self.plan = plan
        p = self.workdir / "adc_iq.bin"
        if p.exists():
            p.unlink()
        self._radar_clock0_s = None
        self.cli_tap.swallow_banner = True        # a silent swap: the host is waiting on a command's reply
        self.restart_radar()
        self._frame0 = self.data_tap.n_in

    def play_next_on_stop(self, plan_source) -> None:
        """When the host configures the radar again (its ``flushCfg``) after a scan was streamed, call
        ``plan_source()`` and :meth:`play` the plan it returns (the table as it is now); the line and the
        rest of the configuration go to the new device program. A host that configures the radar for each
        scan thus scans the table as it is then. ``plan_source`` should have its plan ready: the host's
        CLI command waits for the reply meanwhile."""
        self.plan_source = plan_source

    def _on_cli_line(self, line: str) -> None:
        if (self.plan_source is not None and not self.replay and line.split()[:1] == ["flushCfg"]
                and self.data_tap.n_in > self._frame0):
            plan = self.plan_source()
            if plan is not None:
                self.play(plan)
        if self.replay and line.split()[:1] == ["sensorStart"]:
            if self._replay_thread is None or not self._replay_thread.is_alive():
                self._replay_thread = threading.Thread(target=self._replay, daemon=True, name="replay")
                self._replay_thread.start()

    def _replay(self) -> None:
        wire, ts = self.plan.wire, self.plan.wire_times_s
        time.sleep(0.05)                 # after the CLI's Done
        t0 = time.monotonic()
        for i, w in enumerate(wire):
            if self.realtime and ts is not None:
                due = t0 + (ts[i] - ts[0])
                dt = due - time.monotonic()
                if dt > 0:
                    time.sleep(dt)
            else:
                # as fast as the line: never more than ~8 frames ahead of the UART
                while self.data_tap._uart_end - time.monotonic() > 8 * len(w) * 10 / self.data_tap.baud:
                    time.sleep(0.002)
            self.data_tap.offer(w, time.monotonic())

    # ------------------------------------------------------------------ faults
    def restart_radar(self) -> None:
        """The board resets mid-stream: a new device program (fresh CLI, sensor stopped); the ports stay."""
        old = self.device
        old.stop()
        self._old_devices.append(old)
        self.device = self._start_device()
        self.device_restarts += 1
        self.cli_tap.retarget(self.device.cli_addr)
        if not self.replay:
            self.data_tap.retarget(self.device.data_addr)

    def unplug(self, seconds: float) -> None:
        """Both radar ports vanish for ``seconds`` (USB cable pulled)."""
        self.cli_tap.disappear(seconds)
        self.data_tap.disappear(seconds)

    # ------------------------------------------------------------------
    def close(self) -> None:
        for x in (self.arm, self.gripper, self.cli_tap, self.data_tap, self.can_hub):
            if x is not None:
                try:
                    x.close()
                except Exception:
                    pass
        if self.device is not None:
            self.device.stop()
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> "Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
