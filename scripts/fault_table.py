"""Every injected fault through emulator → taps → RadarLink → recorder, and what the host did (docs/hil.md).

    python scripts/fault_table.py      # prints the markdown table
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N = 60
FAULTS = [
    ("none", {}),
    ("header bytes flipped (frame 20, 2 B)", {"corrupt_header": {20: 2}}),
    ("payload bytes flipped (frame 20, 4 B)", {"corrupt_payload": {20: 4}}),
    ("bytes cut out (frame 20, 37 B)", {"drop_bytes": {20: 37}}),
    ("random bytes inserted (before frame 20, 100 B)", {"garbage": {20: 100}}),
    ("frame sent twice (frame 20)", {"duplicate": {20}}),
    ("frame lost upstream (frame 20)", {"drop_frames": {20}}),
    ("clock jump +10 ms (from frame 20)", {"clock_jump": {20: 2_000_000}}),
    ("stall 1 s (at frame 20)", {"stall": {20: 1.0}}),
    ("constant latency 5 ms", {"latency_s": 5e-3}),
    ("jitter 2 ms", {"jitter_s": 2e-3}),
    ("port disappears 1 s (at frame 20)", {"disappear": {20: 1.0}}),
]


def run() -> list[dict]:
    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "firmware" / "tests"))
    import fgref

    from fusegrasp.config import default_config, to_cfg_lines
    from fusegrasp.links.radar import open_radar
    from fusegrasp.session import open_session
    from fusegrasp.sync import radar_frames_from_session

    from fusegrasp.record import record
    from fusegrasp.emulate.emulator import Emulator, ScanPlan
    from fusegrasp.emulate.tap import Faults

    cfg = default_config()
    lines = to_cfg_lines(cfg)
    p = fgref.parse_cfg_text("\n".join(lines))
    adc = fgref.synth_adc(p, N, np.random.default_rng(0))
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="fgfaults-"))
    for name, kw in FAULTS:
        f = Faults(**kw, seed=2)
        path = tmp / "s.mcap"
        err = ""
        with Emulator(ScanPlan(cfg, adc), faults=f, arm_interface=None) as emu:
            r = open_radar(emu.radar_url, stall_timeout_s=0.5)
            try:
                st = record(path, cfg, radar=r, frames=N, stall_timeout_s=1.5)
                ended = st.ended_by + (f" ({st.error.split(';')[0]})" if st.error else "")
            except Exception as exc:       # an error raised to the caller, file closed
                err = f"{type(exc).__name__}: {str(exc).split(';')[0]}"
                ended = "error"
            finally:
                r.close()
            time.sleep(0.1)
            sent = emu.data_tap.n_in
        s = open_session(path)
        kept = len(s.radar_messages()) if "/radar/frames" in s.topics else 0
        fr = radar_frames_from_session(s) if kept else None
        stats = s.json("/record/stats") or {}
        jumps = 0
        if fr is not None and len(fr.ticks) > 1:
            d = np.diff(fr.ticks.astype(np.int64)) / fr.tick_rate_hz
            jumps = int(np.sum(np.abs(d - cfg.chirp.frame_period_ms * 1e-3) > 1e-3))
        rows.append({"fault": name, "sent": sent, "recorded": kept, "missing": stats.get("radar_missing"),
                     "dup": stats.get("radar_duplicates"), "dropped_B": stats.get("radar_dropped_bytes"),
                     "corrupt": stats.get("radar_corrupt_frames"), "tick_jumps": jumps, "ended": ended, "error": err})
    return rows


def markdown(rows) -> str:
    out = ["| fault | frames sent | recorded | missing (counted) | duplicates dropped | bytes dropped (resync) "
           "| corrupt candidates | tick steps ≠ period | how it ended / error |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['fault']} | {r['sent']} | {r['recorded']} | {r['missing']} | {r['dup']} | {r['dropped_B']} | "
                   f"{r['corrupt']} | {r['tick_jumps']} | {r['error'] or r['ended']} |")
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown(run()))
