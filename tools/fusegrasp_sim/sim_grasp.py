"""A simulated grasp recorded through the real link code: approach with a yaw, close with a force, lift,
release. The simulated arm and gripper sit on a python-can virtual bus; the host drives them with
:class:`fusegrasp.links.arm.ArmLink` while :func:`fusegrasp.record.record` writes the poses and the
whole bus log (frames received and sent) into a session.

    python -m fusegrasp_sim.sim_grasp --out out/grasp.mcap --plot docs/figures/sim_grasp.png

prints the bus load (:func:`fusegrasp.links.arm.print_bus_load`) and what the log decodes into.
"""
from __future__ import annotations

import argparse
import threading
from collections import Counter
from pathlib import Path

import numpy as np

__all__ = ["simulated_grasp", "decode_bus_log", "plot_grasp"]


def simulated_grasp(path, cfg=None, *, object_width_m: float = 0.05, yaw_deg: float = 35.0, force_n: float = 25.0,
                    channel: str = "sim-grasp") -> dict:
    """Record the grasp into the session ``path``; the recorder's stats."""
    import can
    from scipy.spatial.transform import Rotation

    from fusegrasp.config import default_config
    from fusegrasp.links.arm import SimArm, SimGripper, open_arm

    from fusegrasp.record import record

    cfg = cfg or default_config()
    x, y, z, w = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
    yawed = (w, x, y, z)
    sim = SimArm(can.Bus(interface="virtual", channel=channel), cfg.workspace, start_xyz=(0.0, 0.0, 0.30)).start()
    grip = SimGripper(can.Bus(interface="virtual", channel=channel), cfg.gripper, object_width_m=object_width_m).start()
    done, out = threading.Event(), {}
    try:
        with open_arm(f"virtual:{channel}", config=cfg, raw_log=True) as arm:
            arm.read_poses(5, 2.0)
            rec = threading.Thread(target=lambda: out.update(stats=record(path, cfg, arm=arm, stop=done)), daemon=True)
            rec.start()
            try:
                arm.move_to((0.05, 0.02, 0.20), yawed, speed_m_s=0.25)                  # approach with a yaw
                arm.wait_gripper(arm.grasp(object_width_m - 0.02, force_n=force_n, speed_m_s=0.1))
                arm.move_to((0.05, 0.02, 0.30), yawed, speed_m_s=0.25)                  # lift
                arm.wait_gripper(arm.release(speed_m_s=0.1))
            finally:
                done.set()
                rec.join(5.0)
    finally:
        grip.close()
        sim.close()
    return out["stats"].to_dict()


def decode_bus_log(path) -> list[tuple[float, str, dict]]:
    """(host time s, message name, signals) of every CAN frame in the session's bus log, decoded with the
    DBC (cantools); a frame it cannot decode raises cantools' error."""
    from fusegrasp.links.arm import load_dbc
    from fusegrasp.session import open_session
    from fusegrasp.session.mcap_session import CAN_HEADER, TOPIC_ARM_CAN

    db = load_dbc()
    out = []
    for lt, _pt, d in open_session(path).require(TOPIC_ARM_CAN, "for the bus log"):
        arb, _ext, n = CAN_HEADER.unpack_from(d, 0)
        data = d[CAN_HEADER.size:CAN_HEADER.size + n]
        out.append((lt / 1e9, db.get_message_by_frame_id(arb).name, db.decode_message(arb, data, decode_choices=False)))
    return out


def plot_grasp(path, out_png) -> None:
    """Commanded against measured gripper width and force over the grasp (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = decode_bus_log(path)
    t0 = log[0][0]
    st = [(t - t0, s["WIDTH"], s["FORCE"]) for t, n, s in log if n == "GRIP_STATUS"]
    cmd = [(t - t0, s["WIDTH"], s["FORCE"], int(s["MODE"])) for t, n, s in log if n == "GRIP_CMD"]
    ts, wm, fm = np.array(st).T
    t_end = ts[-1]
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    tc = [c[0] for c in cmd] + [t_end]
    a1.step(tc, [1e3 * c[1] for c in cmd] + [1e3 * cmd[-1][1]], where="post", label="commanded (GRIP_CMD.WIDTH)")
    a1.plot(ts, 1e3 * wm, label="measured (GRIP_STATUS.WIDTH)")
    a1.set_ylabel("jaw opening (mm)")
    fc = [c[2] if c[3] == 1 else 0.0 for c in cmd]          # only a grasp commands a holding force
    a2.step(tc, fc + [fc[-1]], where="post", label="commanded (GRIP_CMD.FORCE, grasp)")
    a2.plot(ts, fm, label="measured (GRIP_STATUS.FORCE)")
    a2.set_ylabel("grip force (N)")
    a2.set_xlabel("time (s)")
    for a in (a1, a2):
        a.legend(loc="best", fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle("simulated grasp: approach with a yaw, close with a force, lift, release")
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=100)
    plt.close(fig)


def main(argv=None) -> None:
    from fusegrasp.links.arm import load_dbc, print_bus_load

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/sim_grasp.mcap", help="session file to write")
    ap.add_argument("--plot", help="PNG of commanded against measured width and force")
    args = ap.parse_args(argv)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    simulated_grasp(args.out)
    log = decode_bus_log(args.out)
    names = Counter(n for _t, n, _s in log)
    print_bus_load()
    print(f"bus log {args.out}: {len(log)} frames decoded with the DBC; "
          + ", ".join(f"{n} {names[n]}" for n in sorted(names))
          + f"; messages of the DBC not in the log: {sorted({m.name for m in load_dbc().messages} - set(names)) or 'none'}")
    if args.plot:
        plot_grasp(args.out, args.plot)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
