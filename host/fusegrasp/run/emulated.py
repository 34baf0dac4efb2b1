"""``fusegrasp run --emulated``: start the emulators and fill in their URLs; the run itself is the
robot's (:mod:`.cycle`), device for device by URL.

* radar: fgdevice (the firmware as a host program) behind the emulator's taps
  (:class:`fusegrasp.emulate.Emulator`), fed the ADC frames of the emulated table's scans;
* arm and gripper: the simulated controllers on the emulator's in-process CAN bus (``virtual``);
* camera: the emulated table's camera backend (``simtable://…``);
* the table: an entry point of ``fusegrasp.tables`` (the simulator package's ``tabletop``: the
  generator's scene of ``--scene-seed N``). It knows what the jaws meet and where objects go; it also
  makes the emulated rig's calibration and empty-table scan when the configuration names none.

Faults to inject for the fault table (:data:`FAULTS`) act on the emulated devices only, at the points of
the cycle named in the table; the run's handling of them is the robot's code.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import replace
from pathlib import Path

log = logging.getLogger("fusegrasp.run")

__all__ = ["EmulatedRig", "FAULTS"]

#: fault name -> what is injected (docs/run.md's fault table)
FAULTS = {
    "radar_dropout": "both radar ports vanish for 3 s, 1 s into the first scan",
    "lost_frames": "the data tap drops 20 % of the first scan's frames",
    "arm_reject": "the arm controller's own workspace ends above the first grasp, so it refuses that target",
    "arm_fault": "the arm controller faults (protective stop) on the first grasp move",
    "slip": "the first object held slips out of the jaws once lifted 3 cm",
    "camera_timeout": "the camera's first read sends nothing",
}


class EmulatedRig:
    """The emulators for ``rc`` (a :class:`~.config.RunConfig`); use as a context manager, then
    :attr:`rc` is the configuration with their URLs and :meth:`hooks` the fault injection."""

    def __init__(self, rc, *, table: str = "tabletop", seed: int | None = None, cache=None, faults=()):
        self.rc0, self.table_name, self.seed = rc, table, seed
        self.cache = Path(cache) if cache else Path("out") / "emulated-cache"
        self.faults = list(faults)
        unknown = [f for f in self.faults if f not in FAULTS]
        if unknown:
            raise ValueError(f"unknown emulated fault(s) {', '.join(unknown)}; known: {', '.join(FAULTS)}")
        self.world = self.emu = None
        self.rc = None

    def __enter__(self) -> "EmulatedRig":
        from ..emulate.emulator import Emulator
        from ..plugins import PluginMissing, load_table
        from .config import with_devices

        try:
            make = load_table(self.table_name)
        except PluginMissing as exc:
            raise ValueError(f"--emulated: {exc}") from None
        cfg, r = self.rc0.config, self.rc0.run
        self.world = make(cfg, seed=self.seed, cache=self.cache, drop_xy_m=r.drop_m[:2], drop_radius_m=r.drop_radius_m)
        t0 = time.monotonic()
        files = {}
        if not r.calibration or not r.background:
            cal, bg = self.world.rig_files(self.cache)
            files = {"calibration": r.calibration or str(cal), "background": r.background or str(bg)}
        plan = self.world.scan_plan()
        log.info("emulated table ready in %.1f s: %s", time.monotonic() - t0,
                 ", ".join(f"{o['name']} at {[round(v, 3) for v in o['centre_xy_m']]}" for o in self.world.objects()))
        self.emu = Emulator(plan, arm_interface="virtual", arm_channel=f"fusegrasp-run-{self.world.token}").start()
        self.emu.play_next_on_stop(self.world.scan_plan)
        self.world.attach(self.emu)
        self.rc = with_devices(self.rc0, radar=self.emu.radar_url, arm=self.emu.arm_url, camera=self.world.camera_url,
                               **files)
        return self

    def __exit__(self, *exc) -> None:
        if self.emu is not None:
            self.emu.close()
        if self.world is not None:
            self.world.close()

    # ------------------------------------------------------------------ faults
    def hooks(self) -> dict:
        """The cycle's hooks that inject :attr:`faults` (empty without faults)."""
        f = set(self.faults)
        emu, world = self.emu, self.world
        state = {"scan": 0, "attempt": 0}

        def before_scan(n_scan: int, attempt: int) -> None:
            state["scan"] += 1
            emu.arm.ws = self.rc0.config.workspace          # an injected narrow workspace lasts one attempt
            if state["scan"] != 1:
                return
            if "radar_dropout" in f:
                def pull():
                    time.sleep(1.0)
                    emu.unplug(3.0)
                threading.Thread(target=pull, daemon=True).start()
            if "lost_frames" in f:
                base = emu.data_tap.n_in
                emu.data_tap.faults = replace(emu.data_tap.faults, drop_frames={base + k for k in range(20, 10_000, 5)})

        def before_attempt(n_scan: int) -> None:
            state["attempt"] += 1
            if state["attempt"] == 1:
                if "arm_reject" in f:
                    ws = emu.arm.ws
                    emu.arm.ws = replace(ws, z_m=(ws.z_m[1] - 0.35, ws.z_m[1]))
                if "arm_fault" in f:
                    # the pre-grasp move goes through; the move down to the grasp faults
                    threading.Thread(target=_fault_on_second_move, args=(emu.arm,), daemon=True).start()
                if "slip" in f:
                    world.faults.add("lose_object")

        if "camera_timeout" in f:
            world.faults.add("camera_timeout")
        return {"before_scan": before_scan, "before_attempt": before_attempt} if f else {}


def _fault_on_second_move(arm) -> None:
    """Arm the controller's fault for the move after the next one it acknowledges."""
    done = arm.moves_done
    deadline = time.monotonic() + 30
    while arm.moves_done == done and time.monotonic() < deadline:
        time.sleep(0.005)
    arm.fault_next = True
