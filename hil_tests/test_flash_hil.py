"""Flashing, one test for the emulator and the real board (python-can's back-to-back pattern).

Without ``FUSEGRASP_FLASH_PORT`` it flashes a synthetic image into the bootloader emulator, run as
its own process and reached over ``rfc2217://``, through the same code path as hardware. With
``FUSEGRASP_FLASH_PORT=/dev/ttyUSB0`` (board in flashing mode, SOP 101) and
``FUSEGRASP_FLASH_IMAGE=out/fusegrasp_xwr68xx.bin`` it rewrites the real board's serial flash.
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fusegrasp.flash.flasher import flash_image

PORT = os.environ.get("FUSEGRASP_FLASH_PORT")
IMAGE = os.environ.get("FUSEGRASP_FLASH_IMAGE")

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pyserial 3.5's rfc2217 client


@pytest.fixture
def target(tmp_path):
    if PORT:
        if not IMAGE:
            pytest.skip("FUSEGRASP_FLASH_PORT is set but FUSEGRASP_FLASH_IMAGE is not: no image to flash")
        yield PORT, Path(IMAGE).read_bytes(), None
        return
    from fusegrasp.flash.fixtures import synthetic_image

    out = tmp_path / "got.bin"
    proc = subprocess.Popen([sys.executable, "-m", "fusegrasp.emulate.bootloader", "--out", str(out),
                             "--leading-zeros", "2", "--erase-s", "0.2", "--close-busy-polls", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        yield proc.stdout.readline().strip(), synthetic_image(), out
    finally:
        proc.terminate()
        proc.wait(10)


def test_flash(target):
    url, image, out = target
    report = flash_image(url, image, progress=False)
    assert report.size == len(image) and report.blocks == -(-len(image) // 240)
    if out is not None:
        assert out.read_bytes() == image
