"""Clock-model residual under simulated UART jitter and an injected constant latency (emulator, real time).

    python scripts/clock_residual.py [--frames 300] [--out docs/figures/clock_residual.png]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

CASES = [("none", {}), ("jitter 2 ms", {"jitter_s": 2e-3}), ("latency 5 ms", {"latency_s": 5e-3}),
         ("latency 5 ms + jitter 2 ms", {"latency_s": 5e-3, "jitter_s": 2e-3})]


def run(frames: int = 300, out: str | None = None) -> list[dict]:
    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "firmware" / "tests"))
    import fgref

    from fusegrasp.config import default_config, to_cfg_lines
    from fusegrasp.links.radar import open_radar

    from fusegrasp.emulate.emulator import Emulator, ScanPlan
    from fusegrasp.emulate.tap import Faults

    cfg = default_config()
    lines = to_cfg_lines(cfg)
    p = fgref.parse_cfg_text("\n".join(lines))
    adc = fgref.synth_adc(p, 50, np.random.default_rng(0))
    rows = []
    for name, kw in CASES:
        with Emulator(ScanPlan(cfg, adc), faults=Faults(**kw, seed=1), arm_interface=None, loop=True) as emu, \
                open_radar(emu.radar_url, stall_timeout_s=5) as r:
            r.configure(lines)
            r.read_frames(frames)
            r.stop()
            cm = r.clock_model()
            dev, rx, nb = r.timestamps()
        air = nb * 10.0 / r.data_baud
        res = rx - air - cm.to_host(dev)
        plain = rx - (rx[0] + (dev - dev[0]))            # plain receive stamps against the device clock
        rows.append({"case": name, "frames": int(cm.n), "drift_ppm": cm.drift * 1e6,
                     "residual_rms_ms": cm.residual_rms_s * 1e3, "residual_max_ms": cm.residual_max_s * 1e3,
                     "plain_rx_spread_ms": float(np.ptp(plain - plain.min())) * 1e3,
                     "res": res})
    if out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4))
        for row in rows:
            ax.plot(row["res"] * 1e3, ".", ms=3, label=f"{row['case']}: rms {row['residual_rms_ms']:.2f} ms")
        ax.set_xlabel("frame")
        ax.set_ylabel("receive time − airtime − model (ms)")
        ax.set_title("Radar clock model residual (emulator, 100 fps, 921600 baud)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    for row in rows:
        row.pop("res")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--out", default="docs/figures/clock_residual.png")
    a = ap.parse_args(argv)
    rows = run(a.frames, a.out)
    print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
