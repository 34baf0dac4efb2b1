"""``fusegrasp run --emulated``: start the emulators and fill in their URLs; the run itself is the
robot's (:mod:`.cycle`), device for device by URL.

The emulators run in a process of their own (``python -m fusegrasp.run.emulated``), so the run's
process holds what the robot's would and no more (its peak RSS is the host's):

* radar: fgdevice (the firmware as a host program) behind the emulator's taps
  (:class:`fusegrasp.emulate.Emulator`), fed the ADC frames of the emulated table's scans;
* arm and gripper: the simulated controllers on the emulator's loopback CAN bus (``tcp_hub``);
* camera: the emulated table's camera, served on loopback (``simtable://HOST:PORT``, a camera backend
  of the simulator package);
* the table: an entry point of ``fusegrasp.tables``, the generator's scene of ``--scene-seed N`` —
  the simulator package's ``physics`` (default: the grasp trials' MuJoCo world decides what the jaws
  meet, what slips, topples or falls) or ``tabletop`` (kinematic: the jaws meet what lies between them,
  nothing slips unless injected). It also makes the emulated rig's calibration and empty-table scan when
  the configuration names none.

The run tells the emulators' process where the cycle is (``before_scan``, ``before_attempt``): before
a scan it waits there until the table as it is then has been simulated (the emulated radar's scan of
it), and the faults to inject for the fault table (:data:`FAULTS`) act on the emulated devices at those
points. The run's handling of them is the robot's code.
"""
from __future__ import annotations

import json
import logging
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

log = logging.getLogger("fusegrasp.run")

__all__ = ["EmulatedRig", "FAULTS", "serve"]

#: fault name -> what is injected (docs/run.md's fault table)
FAULTS = {
    "radar_dropout": "both radar ports vanish for 3 s, 1 s into the first scan",
    "lost_frames": "the data tap drops every 5th frame of the first scan (20 %)",
    "arm_reject": "the arm controller's own workspace ends above the first grasp, so it refuses that target",
    "arm_fault": "the arm controller faults (protective stop) on the first grasp's move down",
    "slip": "the first object held slips out of the jaws once lifted 3 cm",
    "camera_timeout": "the camera's first read sends nothing",
}


class EmulatedRig:
    """The emulators for ``rc`` (a :class:`~.config.RunConfig` read from ``config_path``); use as a
    context manager, then :attr:`rc` is the configuration with their URLs and :meth:`hooks` tells the
    emulators' process where the cycle is (for the injected faults)."""

    def __init__(self, rc, config_path=None, *, table: str = "physics", seed: int | None = None, cache=None,
                 faults=(), start_timeout_s: float = 900.0):
        self.rc0, self.config_path, self.table_name, self.seed = rc, config_path, table, seed
        # absolute: the rig files it makes are handed to a configuration that resolves paths against its own folder
        self.cache = (Path(cache) if cache else Path("out") / "emulated-cache").resolve()
        self.faults = list(faults)
        unknown = [f for f in self.faults if f not in FAULTS]
        if unknown:
            raise ValueError(f"unknown emulated fault(s) {', '.join(unknown)}; known: {', '.join(FAULTS)}")
        self.start_timeout_s = start_timeout_s
        self.proc: subprocess.Popen | None = None
        self.rc = None
        self.info: dict = {}

    def __enter__(self) -> "EmulatedRig":
        from .config import with_devices

        args = {"config": str(self.config_path) if self.config_path else None, "table": self.table_name,
                "seed": self.seed, "cache": str(self.cache), "faults": self.faults}
        self.proc = subprocess.Popen([sys.executable, "-m", "fusegrasp.run.emulated", json.dumps(args)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        line = self._read_line(self.start_timeout_s)
        if line is None:
            self.__exit__()
            raise ValueError("--emulated: the emulators did not start (see their log above)")
        self.info = json.loads(line)
        if "error" in self.info:
            self.__exit__()
            raise ValueError(f"--emulated: {self.info['error']}")
        r = self.rc0.run
        files = {k: getattr(r, k) or self.info[k] for k in ("calibration", "background")}
        self.rc = with_devices(self.rc0, radar=self.info["radar"], arm=self.info["arm"], camera=self.info["camera"],
                               **files)
        return self

    def _read_line(self, timeout_s: float) -> str | None:
        out: list[str] = []
        th = threading.Thread(target=lambda: out.append(self.proc.stdout.readline()), daemon=True)
        th.start()
        th.join(timeout_s)
        return out[0].strip() if out and out[0].strip() else None

    def tell(self, event: str) -> None:
        """Tell the emulators' process where the cycle is, and wait until it has acted on it (before a
        scan: until the emulated radar has the table's scan simulated, minutes at most)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        try:
            self.proc.stdin.write(event + "\n")
            self.proc.stdin.flush()
            self._read_line(self.start_timeout_s)
        except OSError:
            pass

    def hooks(self) -> dict:
        """The cycle's hooks: where it is, for the injected faults and so that a scan starts when the
        emulated radar has the table as it is now simulated (a robot's radar needs no such wait)."""
        return {"before_scan": lambda **kw: self.tell("before_scan"),
                "before_attempt": lambda **kw: self.tell("before_attempt")}

    def __exit__(self, *exc) -> None:
        if self.proc is not None:
            try:
                self.proc.stdin.close()           # the emulators end when their stdin does
                self.proc.wait(15)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.terminate()
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
            self.proc = None


# ---------------------------------------------------------------------------------------------- the process
def serve(args: dict) -> int:
    """The emulators' process: start them, print their URLs as one JSON line, act on the cycle's events
    (stdin lines) until stdin closes."""
    from ..emulate.emulator import Emulator
    from ..plugins import PluginMissing, load_table
    from .config import load_run_config

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a Ctrl-C is the run's to handle: the arm must stay up
    try:
        rc = load_run_config(args.get("config"))
        make = load_table(args["table"])
    except (ValueError, PluginMissing) as exc:
        print(json.dumps({"error": str(exc)}), flush=True)
        return 2
    cfg, r = rc.config, rc.run
    cache = Path(args["cache"])
    world = make(cfg, seed=args.get("seed"), cache=cache, drop_xy_m=r.drop_m[:2], drop_radius_m=r.drop_radius_m)
    t0 = time.monotonic()
    cal, bg = world.rig_files(cache)
    plan = world.scan_plan()
    log.info("emulated table ready in %.1f s: %s", time.monotonic() - t0,
             ", ".join(f"{o['name']} at {[round(v, 3) for v in o['centre_xy_m']]}" for o in world.objects()))
    emu = Emulator(plan, arm_interface="tcp_hub").start()
    emu.play_next_on_stop(world.scan_plan)
    world.attach(emu)
    camera = world.serve_camera()
    print(json.dumps({"radar": emu.radar_url, "arm": emu.arm_url, "camera": camera, "calibration": str(cal),
                      "background": str(bg), "objects": world.objects()}), flush=True)
    faults, state = set(args.get("faults") or ()), {"before_scan": 0, "before_attempt": 0}
    ws0 = emu.arm.ws
    if "camera_timeout" in faults:
        world.faults.add("camera_timeout")
    try:
        for line in sys.stdin:
            ev = line.strip()
            if ev in state:
                state[ev] += 1
                _inject(ev, state[ev], faults, emu, world, ws0)
            if ev == "before_scan":
                world.scan_plan()           # the table as it is now, simulated before the host configures
            print("ok", flush=True)
    finally:
        emu.close()
        world.close()
    return 0


def _inject(event: str, n: int, faults: set, emu, world, ws0) -> None:
    if event == "before_scan":
        emu.arm.ws = ws0                        # an injected narrow workspace lasts one attempt
        if n != 1:                              # the injected losses last one scan
            emu.data_tap.faults = replace(emu.data_tap.faults, drop_frames=set())
            return
        if "radar_dropout" in faults:
            def pull():
                time.sleep(1.0)
                emu.unplug(3.0)
            threading.Thread(target=pull, daemon=True).start()
        if "lost_frames" in faults:
            base = emu.data_tap.n_in
            emu.data_tap.faults = replace(emu.data_tap.faults, drop_frames={base + k for k in range(20, 100_000, 5)})
    elif event == "before_attempt" and n == 1:
        if "arm_reject" in faults:
            emu.arm.ws = replace(ws0, z_m=(ws0.z_m[1] - 0.35, ws0.z_m[1]))
        if "arm_fault" in faults:
            threading.Thread(target=_fault_on_second_move, args=(emu.arm,), daemon=True).start()
        if "slip" in faults:
            world.faults.add("lose_object")


def _fault_on_second_move(arm) -> None:
    """The pre-grasp move goes through; the next one (down to the grasp) ends in a fault."""
    done = arm.moves_done
    deadline = time.monotonic() + 30
    while arm.moves_done == done and time.monotonic() < deadline:
        time.sleep(0.005)
    arm.fault_next = True


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    raise SystemExit(serve(json.loads(sys.argv[1])))
