"""Generate the DSP test vectors the C unit tests read (host build and QEMU alike).

    python firmware/tests/gen_vectors.py OUT_DIR [--stock-cfg PATH]

Deterministic (fixed seeds). Files (all little-endian):
  fft_<n>.in / .ref           complex64 input, complex128 numpy.fft.fft of it
  sg_coeffs_scipy.txt         "w o pos c..." = scipy.signal.savgol_coeffs(w, o, pos=pos, use='dot'), every odd
                              w in 3..31, at the centre for o <= 7 and at the edge positions mode='interp' uses
                              for o <= 4: where SciPy's unscaled lstsq is itself accurate to 1e-10 (above that
                              it drifts: savgol_coeffs(31, 30) is ~0 instead of the unit impulse)
  sg_coeffs_exact.txt         the same least-squares coefficients in exact rational arithmetic (Gram-Schmidt
                              over the integer sample positions), for every o < w: the reference above SciPy's range
  sg_<w>_<o>.in / .ref        complex64 input (N = 256), complex128 savgol_filter(mode='interp')
  chain_<name>.cfg/.adc/.ref  a .cfg, int16 I/Q ADC frames, complex128 (frames, C, M) reference profiles
  chain_list.txt              "name frames channels bins sat_mask" per chain case
"""
from __future__ import annotations

import argparse
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fgref  # noqa: E402

from fusegrasp.config import RangePhaseComp, default_config, to_cfg_lines  # noqa: E402

SCIPY_CENTRE_MAX_ORDER = 7
SCIPY_EDGE_MAX_ORDER = 4


def exact_basis(w: int) -> list[tuple[list[Fraction], Fraction]]:
    """Orthogonal (unnormalised) polynomials of degree 0..w-1 sampled at the positions -h..h, exactly."""
    x = [Fraction(i - w // 2) for i in range(w)]
    basis: list[tuple[list[Fraction], Fraction]] = []
    for k in range(w):
        v = [xi ** k for xi in x]
        for b, bb in basis:
            d = sum(vi * bi for vi, bi in zip(v, b)) / bb
            v = [vi - d * bi for vi, bi in zip(v, b)]
        basis.append((v, sum(vi * vi for vi in v)))
    return basis


def exact_coeffs(basis, o: int, pos: int) -> list[float]:
    """Least-squares fit of degree o evaluated at ``pos``: sum_k b_k[i] b_k[pos] / <b_k, b_k>."""
    w = len(basis)
    return [float(sum(b[i] * b[pos] / bb for b, bb in basis[:o + 1])) for i in range(w)]


def write_complex(path: Path, a: np.ndarray, dtype) -> None:
    np.ascontiguousarray(a.astype(dtype)).tofile(path)


def fft_vectors(out: Path, rng) -> None:
    for n in (64, 256, 1024):
        x = ((rng.standard_normal(n) + 1j * rng.standard_normal(n)) * 1000).astype(np.complex64)
        write_complex(out / f"fft_{n}.in", x, np.complex64)
        write_complex(out / f"fft_{n}.ref", np.fft.fft(x.astype(np.complex128)), np.complex128)


def sg_vectors(out: Path, rng) -> None:
    lines_s, lines_q = [], []
    for w in range(3, 32, 2):
        basis = exact_basis(w)
        for o in range(w):
            for pos in sorted({w // 2, 0, w - 1, 1}):
                c = exact_coeffs(basis, o, pos)
                lines_q.append(f"{w} {o} {pos} " + " ".join(f"{v:.17g}" for v in c))
                if o <= (SCIPY_CENTRE_MAX_ORDER if pos == w // 2 else SCIPY_EDGE_MAX_ORDER):
                    cs = savgol_coeffs(w, o, pos=pos, use="dot")
                    lines_s.append(f"{w} {o} {pos} " + " ".join(f"{v:.17g}" for v in cs))
    (out / "sg_coeffs_scipy.txt").write_text("\n".join(lines_s) + "\n")
    (out / "sg_coeffs_exact.txt").write_text("\n".join(lines_q) + "\n")
    for w, o in ((7, 2), (5, 4), (31, 4), (3, 0), (15, 6)):
        x = ((rng.standard_normal(256) + 1j * rng.standard_normal(256)) * 500 + 80).astype(np.complex64)
        xd = x.astype(np.complex128)
        y = savgol_filter(xd.real, w, o, mode="interp") + 1j * savgol_filter(xd.imag, w, o, mode="interp")
        write_complex(out / f"sg_{w}_{o}.in", x, np.complex64)
        write_complex(out / f"sg_{w}_{o}.ref", y, np.complex128)


def chain_case(out: Path, name: str, cfg_text: str, n_frames: int, rng, **synth) -> str:
    p = fgref.parse_cfg_text(cfg_text)
    adc = fgref.synth_adc(p, n_frames, rng, **synth)
    ref = fgref.reference_frames(adc, p)
    (out / f"chain_{name}.cfg").write_text(cfg_text)
    adc.tofile(out / f"chain_{name}.adc")
    write_complex(out / f"chain_{name}.ref", ref, np.complex128)
    sat = 0
    x = adc.reshape(n_frames, p.num_loops, len(p.tx_order), 4, p.num_samples, 2)
    hit = (np.abs(x.astype(np.int32)) >= 32767).any(axis=(1, 4, 5))     # (frames, slot, rx)
    for s in range(len(p.tx_order)):
        for r in range(4):
            if hit[:, s, r].any():
                sat |= 1 << (s * 4 + r)
    return f"{name} {n_frames} {p.num_channels} {p.num_bins} {sat}"


def chain_vectors(out: Path, rng, stock_cfg: Path | None) -> None:
    cases = []
    cfg = default_config()
    cases.append(chain_case(out, "default", "\n".join(to_cfg_lines(cfg)) + "\n", 3, rng))

    cfg2 = cfg.replace(chirp={"num_loops": 4}, gate={"first_bin": 10, "num_bins": 18},
                       processing={"sg_window_length": 0, "sg_polyorder": 0, "window": "rect"})
    gains = np.exp(1j * np.linspace(0, 2.5, 8)) * np.linspace(0.6, 0.95, 8)
    comp = RangePhaseComp.from_channel_gains(0.05, gains)
    text = "\n".join(to_cfg_lines(cfg2, comp)).replace("adcbufCfg -1 0 1 1 1", "adcbufCfg -1 0 0 1 1") + "\n"
    cases.append(chain_case(out, "loops_rect_cal", text, 2, rng))

    cases.append(chain_case(out, "saturated", "\n".join(to_cfg_lines(cfg)) + "\n", 1, rng, saturate_channel=5))

    one_tx = "\n".join(to_cfg_lines(cfg.replace(gate={"first_bin": 30, "num_bins": 12},
                                                processing={"sg_window_length": 15, "sg_polyorder": 4})))
    one_tx = one_tx.replace("channelCfg 15 5 0", "channelCfg 15 1 0").replace(
        "chirpCfg 1 1 0 0 0 0 0 4\n", "").replace("frameCfg 0 1 ", "frameCfg 0 0 ")
    one_tx = one_tx.replace("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 30",
                            "profileCfg 0 60 7 3 62 0 0 30 1 512 9000 0 0 30")
    cases.append(chain_case(out, "one_tx_n512", one_tx + "\n", 2, rng, targets=((40.2, 5000.0),)))

    if stock_cfg is not None and stock_cfg.is_file():
        cases.append(chain_case(out, "ti_stock", stock_cfg.read_text(), 1, rng, noise_rms=3.0,
                                targets=((11.0, 500.0),)))
    (out / "chain_list.txt").write_text("\n".join(cases) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--stock-cfg", type=Path, default=None)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261213)
    fft_vectors(args.out, rng)
    sg_vectors(args.out, rng)
    chain_vectors(args.out, rng, args.stock_cfg)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
