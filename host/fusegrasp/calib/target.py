"""The printed calibration target: a checkerboard, its geometry and a printable PNG.

Board frame (OpenCV's): origin at the first inner corner, x along the rows of corners (columns), y
down the columns, z into the board; the printed side faces −z. ``cv2.findChessboardCorners`` returns
the inner corners row by row, in the order of :meth:`Checkerboard.object_points`.

The default board, 9 × 6 inner corners of 25 mm (10 × 7 squares, 250 × 175 mm), fits A4 landscape
with a white margin (the detector needs a quiet zone around the outer squares). Print it at 100 %
("actual size", no fit-to-page) and measure one square: a printer that scales by 1 % scales the
hand-eye translation by the same 1 % along the view — give ``--square-mm`` the measured size.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Checkerboard", "DEFAULT_BOARD", "A4_LANDSCAPE_MM", "board_image", "write_target_png"]

A4_LANDSCAPE_MM = (297.0, 210.0)


@dataclass(frozen=True)
class Checkerboard:
    """``cols`` × ``rows`` inner corners at ``square_m`` pitch."""
    cols: int = 9
    rows: int = 6
    square_m: float = 0.025

    def __post_init__(self):
        if self.cols < 3 or self.rows < 3 or self.cols == self.rows:
            # equal counts make the board's orientation ambiguous by a quarter turn
            raise ValueError(f"checkerboard: {self.cols} x {self.rows} inner corners; need at least 3 x 3 and "
                             "different counts (a square board is ambiguous by a quarter turn)")
        if not (np.isfinite(self.square_m) and 0.003 <= self.square_m <= 0.2):
            raise ValueError(f"checkerboard: square {self.square_m} m is outside 3-200 mm")

    @property
    def pattern_size(self) -> tuple[int, int]:
        """``(cols, rows)`` as ``cv2.findChessboardCorners`` takes it."""
        return (self.cols, self.rows)

    @property
    def size_m(self) -> tuple[float, float]:
        """Outer size of the squares, ``((cols + 1)·s, (rows + 1)·s)``."""
        return ((self.cols + 1) * self.square_m, (self.rows + 1) * self.square_m)

    @property
    def centre_m(self) -> np.ndarray:
        """The board's centre in its own frame (the middle of the inner corners)."""
        return np.array([(self.cols - 1) * self.square_m / 2, (self.rows - 1) * self.square_m / 2, 0.0])

    def object_points(self) -> np.ndarray:
        """(cols·rows, 3) float32 corner positions in the board frame, in the detector's order."""
        j, i = np.mgrid[0:self.rows, 0:self.cols]
        return np.stack([i.ravel() * self.square_m, j.ravel() * self.square_m, np.zeros(i.size)], -1).astype(np.float32)

    def is_black(self, x_m, y_m) -> np.ndarray:
        """Whether board-frame points fall on a black square (the square whose corner is the origin's
        upper left, x and y < 0, is black); False outside the squares (the white margin)."""
        s = self.square_m
        i = np.floor(np.asarray(x_m) / s).astype(int) + 1
        j = np.floor(np.asarray(y_m) / s).astype(int) + 1
        inside = (i >= 0) & (i <= self.cols) & (j >= 0) & (j <= self.rows)
        return inside & ((i + j) % 2 == 0)


DEFAULT_BOARD = Checkerboard()


def board_image(board: Checkerboard = DEFAULT_BOARD, *, dpi: int = 300,
                paper_mm: tuple[float, float] = A4_LANDSCAPE_MM) -> np.ndarray:
    """The board centred on a white page, as an 8-bit grey image at ``dpi`` (pixel centres sampled)."""
    w_px, h_px = (round(paper_mm[0] / 25.4 * dpi), round(paper_mm[1] / 25.4 * dpi))
    bw, bh = board.size_m
    if bw * 1e3 > paper_mm[0] - 20 or bh * 1e3 > paper_mm[1] - 20:
        raise ValueError(f"checkerboard {bw * 1e3:.0f} x {bh * 1e3:.0f} mm does not fit {paper_mm[0]:.0f} x "
                         f"{paper_mm[1]:.0f} mm paper with a 10 mm margin")
    px_m = 0.0254 / dpi
    u = (np.arange(w_px) + 0.5) * px_m - paper_mm[0] / 2e3 + board.centre_m[0]
    v = (np.arange(h_px) + 0.5) * px_m - paper_mm[1] / 2e3 + board.centre_m[1]
    black = board.is_black(u[None, :], v[:, None])
    return np.where(black, 0, 255).astype(np.uint8)


def write_target_png(path, board: Checkerboard = DEFAULT_BOARD, *, dpi: int = 300) -> Path:
    """Write the printable target (PNG with its physical resolution stored, so it prints at size)."""
    import cv2

    img = board_image(board, dpi=dpi)
    # a caption in the margin: what it is and how to print it
    text = (f"FuseGrasp hand-eye target: {board.cols} x {board.rows} inner corners, {board.square_m * 1e3:g} mm "
            f"squares. Print at 100 % (no scaling); measure a square.")
    cv2.putText(img, text, (int(0.03 * img.shape[1]), int(0.97 * img.shape[0])), cv2.FONT_HERSHEY_SIMPLEX,
                dpi / 300 * 0.9, 0, max(1, dpi // 150), cv2.LINE_8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9, cv2.IMWRITE_PNG_BILEVEL, 1])
    if not ok:
        raise OSError(f"{path}: PNG encoding failed")
    data = _with_phys(bytes(buf), dpi)
    path.write_bytes(data)
    return path


def _with_phys(png: bytes, dpi: int) -> bytes:
    """``png`` with a pHYs chunk (pixels per metre) after the header, so printers keep the size."""
    import struct
    import zlib

    ppm = round(dpi / 0.0254)
    body = b"pHYs" + struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
    end_ihdr = 8 + 4 + 4 + 13 + 4
    return png[:end_ihdr] + chunk + png[end_ihdr:]
