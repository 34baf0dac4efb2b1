"""Firmware budgets (docs/design.md §7), printed, nothing asserted.

1. Instructions per frame: the QEMU image under ``-icount shift=0`` (QEMU's PMU cycle counter then
   advances exactly one count per guest instruction, docs/references.md), streaming synthetic frames; the
   firmware reports the counts of its chirp accumulation and of its processing + packing per frame
   (queryDemoStatus). Compared with the R4F's cycles per frame period (200 MHz x period): the
   headroom assumes one cycle per instruction, which the R4F's VFP code will not reach (its CPI is
   above 1), so read it as an upper bound and want it well above the 5x target.
2. Bytes per frame against the data UART's line rate (8N1) and the 80 % budget.
3. Code and data size of the R4F image (build/r4f/fg_iwr6843_nosdk.elf, linked for the MSS TCMs)
   against the TCM sizes of the limits table.

    .venv/bin/python scripts/bench_firmware.py [--frames N]
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "tests"))
import fgqemu  # noqa: E402
import fgref  # noqa: E402

from fusegrasp.config import default_config, load_limits, to_cfg_lines  # noqa: E402

#: a TI stock demo .cfg to measure beside the default (optional; not in the repository: --stock-cfg)
STOCK_CFG = None


def measure(lines: list[str], n_frames: int, tmp: Path, label: str) -> dict:
    p = fgref.parse_cfg_text("\n".join(lines))
    adc = fgref.synth_adc(p, n_frames, np.random.default_rng(1))
    path = tmp / f"bench_{label}.adc"
    adc.tofile(path)
    with fgqemu.QemuFirmware(path, icount=True) as fw:
        fw.configure(lines)
        frames = fw.read_frames(n_frames, timeout=300)
        status = fw.command("queryDemoStatus")
    proc = [int(v) for v in re.search(r"Processing ticks per frame \(last/max\): (\d+) / (\d+)", status).groups()]
    acc = [int(v) for v in re.search(r"Chirp accumulation ticks per frame \(last/max\): (\d+) / (\d+)",
                                     status).groups()]
    return {"label": label, "p": p, "proc_max": proc[1], "acc_max": acc[1], "bytes": frames[0].packet_len,
            "frames": len(frames)}


def sizes() -> dict:
    elf = ROOT / "firmware" / "build" / "r4f" / "fg_iwr6843_nosdk.elf"
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^\.(\w+)\s+(\d+)", out, re.M)}
    return {"code": sec.get("vectors", 0) + sec.get("text", 0) + sec.get("rodata", 0) + sec.get("ARM", 0),
            "data": sec.get("data", 0) + sec.get("bss", 0), "stack": sec.get("stack", 0), "sections": sec}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--stock-cfg", type=Path, default=STOCK_CFG,
                    help="also measure this TI demo .cfg (e.g. the SDK's 2-D out-of-box profile)")
    args = ap.parse_args(argv)
    subprocess.run(["make", "-C", str(ROOT / "firmware"), "-s", "qemu", "r4f"], check=True)
    lim = load_limits()
    cpu_hz, tcma, tcmb = lim["mss"]["cpu_hz"], lim["mss"]["tcma_bytes"], lim["mss"]["tcmb_bytes"]
    budget = lim["link"]["budget_fraction"]
    import tempfile

    cases = [("default (docs/design.md §3: 2 TX x 4 RX x 256, S-G 7/2, Hann, 16 bins, 100 fps)",
              to_cfg_lines(default_config()))]
    if args.stock_cfg is not None:
        cases.append((f"TI demo cfg {args.stock_cfg.name}", args.stock_cfg.read_text().splitlines()))
    print("Firmware budgets (QEMU versatilepb -cpu cortex-r5f -icount shift=0, Cortex-R4F build)")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, lines) in enumerate(cases):
            r = measure(lines, args.frames, Path(tmp), f"case{i}")
            p = r["p"]
            period_s = p.frame_period_ms * 1e-3
            cycles = cpu_hz * period_s
            total = r["proc_max"] + r["acc_max"]
            line_rate = p.data_baud / lim["link"]["bits_per_byte"]
            load = r["bytes"] / period_s / line_rate
            print(f"\n[{label}]")
            print(f"  instructions per frame (max over {r['frames']} frames): {total:,} "
                  f"= chirp accumulation {r['acc_max']:,} + processing and packing {r['proc_max']:,}")
            print(f"  R4F cycles per frame period: {cpu_hz / 1e6:.0f} MHz x {p.frame_period_ms:g} ms = {cycles:,.0f}"
                  f"  ->  headroom {cycles / total:.1f}x at 1 cycle/instruction (target >= 5x)")
            print(f"  bytes per frame: {r['bytes']} ({p.num_channels} ch x {p.num_bins} bins) -> "
                  f"{r['bytes'] / period_s:,.0f} B/s = {100 * load:.1f}% of {p.data_baud} baud 8N1 "
                  f"({line_rate:,.0f} B/s; budget {100 * budget:.0f}%)")
    s = sizes()
    print("\n[R4F image build/r4f/fg_iwr6843_nosdk.elf: core + app + SDK-free board parts, no SDK drivers]")
    print(f"  code + constants (TCMA): {s['code']:,} B of {tcma:,} B ({100 * s['code'] / tcma:.1f}%)")
    print(f"  data + bss (TCMB): {s['data']:,} B + stack {s['stack']:,} B = {s['data'] + s['stack']:,} B of "
          f"{tcmb:,} B ({100 * (s['data'] + s['stack']) / tcmb:.1f}%)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
