"""Write the printable hand-eye target (docs/figures/handeye_target_a4.png, 300 dpi, A4 landscape).

    PYTHONPATH=host python scripts/make_target.py [--out PATH] [--dpi N]
"""
from __future__ import annotations

import argparse

from fusegrasp.calib.target import DEFAULT_BOARD, write_target_png

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("--out", default="docs/figures/handeye_target_a4.png")
ap.add_argument("--dpi", type=int, default=300)
a = ap.parse_args()
print(f"wrote {write_target_png(a.out, DEFAULT_BOARD, dpi=a.dpi)}")
