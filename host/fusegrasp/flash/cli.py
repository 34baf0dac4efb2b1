"""``fusegrasp metaimage`` and ``fusegrasp flash`` (registered by ``fusegrasp.cli.build_parser``)."""
from __future__ import annotations

import argparse
import glob
import logging
import sys
from pathlib import Path

from ..cliargs import input_file, nonnegative_int, output_file, positive_float

log = logging.getLogger("fusegrasp.flash")

#: where `make -C firmware` puts the MSS (Cortex-R4F) ELF
DEFAULT_MSS_GLOB = "firmware/build/r4f/*.elf"


def add_subcommands(sub) -> None:
    """Add ``metaimage`` and ``flash`` to the ``fusegrasp`` subparsers."""
    m = sub.add_parser("metaimage", help="build or check an xWR6843 meta image (MSS + TI's BSS [+ DSS])",
                       description="Build the xWR68xx multicore meta image from the firmware's R4F ELF (or an "
                       "RPRC .bin) and TI's radar-subsystem image, or (--info) check and describe one.")
    m.add_argument("--mss", type=input_file, help=f"MSS image: R4F ELF or RPRC (default: the one {DEFAULT_MSS_GLOB})")
    m.add_argument("--bss", type=input_file, help="TI's xwr68xx_radarss_rprc.bin from the mmWave SDK (required to build)")
    m.add_argument("--dss", type=input_file, help="optional DSS image (C674x ELF or RPRC)")
    m.add_argument("--shmem-alloc", type=_word, default=None,
                   help="shMemAlloc header word (default 6, as in TI's IWR6843 demo image [U])")
    m.add_argument("-o", "--out", type=output_file, default="out/fusegrasp_xwr68xx.bin", help="output .bin")
    m.add_argument("--info", type=input_file, metavar="IMAGE", help="check and describe IMAGE instead of building")
    m.set_defaults(func=_cmd_metaimage)

    f = sub.add_parser("flash", help="flash a meta image through the ROM bootloader (UART, board in SOP 101)",
                       description="Flash IMAGE to the board's serial flash over its CLI UART, as UniFlash "
                       "does. The image is validated first. Without --port the board is found by USB ID.")
    f.add_argument("image", nargs="?", type=input_file, help="meta image .bin (from `fusegrasp metaimage`)")
    f.add_argument("--port", help="CLI port or URL: /dev/ttyUSB0, COM3, rfc2217://host:port (default: discover)")
    f.add_argument("--list", action="store_true", help="list the radar boards found and exit")
    f.add_argument("--version-only", action="store_true",
                   help="do not flash: ask the running firmware (functional mode) for `version` and exit")
    f.add_argument("--erase-timeout", type=positive_float, default=120.0, help="seconds to wait for ERASE (default 120)")
    f.add_argument("--ack-timeout", type=positive_float, default=3.0, help="seconds to wait per command (default 3)")
    f.add_argument("--break-timeout", type=positive_float, default=2.0, help="seconds per BREAK attempt (default 2)")
    f.add_argument("--close-timeout", type=positive_float, default=20.0, help="seconds of CLOSE status polling (default 20)")
    f.add_argument("--retries", type=nonnegative_int, default=3, help="resends of a NACKed packet (default 3)")
    f.add_argument("--restarts", type=nonnegative_int, default=1, help="restarts from BREAK after a lost link (default 1)")
    f.add_argument("--close-arg", choices=("file-type", "storage"), default="file-type",
                   help="CLOSE's argument: the file type (UniFlash) or the storage type (other tools)")
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    f.add_argument("--check-version", choices=("ask", "yes", "no"), default="ask",
                   help="afterwards, ask for the board's firmware `version` on the CLI port "
                        "(ask: only when interactive; yes: wait for Enter; no: skip)")
    f.set_defaults(func=_cmd_flash)


def _word(text: str) -> int:
    """A header word in decimal or with a 0x/0o/0b prefix (its range is the builder's check)."""
    try:
        return int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text}: expected a whole number (0x... for hex)") from None


def _read(path: str, what: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{what} {path} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {path} is a directory") from None


def _default_mss() -> str:
    found = sorted(glob.glob(DEFAULT_MSS_GLOB))
    if len(found) == 1:
        return found[0]
    if not found:
        raise ValueError(f"no MSS ELF found at {DEFAULT_MSS_GLOB}: build the firmware (make -C firmware r4f "
                         "for the SDK-free build, make -C firmware iwr6843 with TI's SDK) or pass --mss")
    raise ValueError(f"several ELFs match {DEFAULT_MSS_GLOB} ({', '.join(found)}): pass --mss")


def _discover_cli(find_board_ports) -> str:
    from ..links.errors import DeviceNotFound

    board = find_board_ports()
    if board.cli is None:
        raise DeviceNotFound(f"found {board.describe()} but could not tell its CLI port: pass --port")
    print(f"using {board.describe()}")
    return board.cli


def _read_metaimage(path: str):
    """The checked meta image at ``path`` (bytes, MetaImage); errors name the file."""
    from .metaimage import MetaImageError, read_metaimage

    data = _read(path, "image")
    try:
        return data, read_metaimage(data)
    except MetaImageError as exc:
        raise MetaImageError(f"{path}: {exc}") from None


def _cmd_metaimage(args) -> int:
    from .metaimage import DEFAULT_SHMEM_ALLOC, build_xwr68xx_image, read_metaimage

    if args.info:
        _, info = _read_metaimage(args.info)
        print(info.describe())
        print(f"{args.info}: OK")
        return 0
    mss_path = args.mss or _default_mss()
    mss = _read(mss_path, "MSS image")
    bss = _read(args.bss, "BSS image") if args.bss else None
    dss = _read(args.dss, "DSS image") if args.dss else None
    image = build_xwr68xx_image(mss, bss, dss, shmem_alloc=DEFAULT_SHMEM_ALLOC if args.shmem_alloc is None
                                else args.shmem_alloc,
                                names=(f"MSS image {mss_path}", f"BSS image {args.bss}", f"DSS image {args.dss}"))
    info = read_metaimage(image)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(image)
    print(info.describe())
    print(f"wrote {out} (MSS from {mss_path})")
    print("note: a synthetic or CI-built image exercises the builder and the flasher, not a boot on silicon")
    return 0


def _cmd_flash(args) -> int:
    from ..links.discovery import describe_ports, find_board_ports, list_boards
    from ..links.errors import LinkError
    from .flasher import FUNCTIONAL_MODE_HELP, check_version, flash_image

    if args.list:
        boards = list_boards()
        for b in boards:
            print(b.describe())
        if not boards:
            print("no radar board found; " + describe_ports())
        return 0
    if args.version_only:
        port = args.port or _discover_cli(find_board_ports)
        print(check_version(port))
        return 0
    if not args.image:
        raise ValueError("no IMAGE given (build one with `fusegrasp metaimage`)")
    image, info = _read_metaimage(args.image)          # refuse a bad image before touching any port
    port = args.port
    if port is None:
        port = _discover_cli(find_board_ports)
    print(f"flashing {args.image} ({len(image)} bytes, {len(info.files)} files) to {port} at 115200 8N1")
    report = flash_image(port, image, ack_timeout_s=args.ack_timeout, break_timeout_s=args.break_timeout,
                         erase_timeout_s=args.erase_timeout, close_timeout_s=args.close_timeout,
                         block_retries=args.retries, restarts=args.restarts, close_arg=args.close_arg,
                         progress=not args.no_progress)
    print(report.summary())
    print("the ROM accepted the image (CLOSE ACKed, status SUCCESS).")
    print(FUNCTIONAL_MODE_HELP)
    want = args.check_version == "yes" or (args.check_version == "ask" and sys.stdin.isatty())
    if want:
        try:
            input("Press Enter once the board is in functional mode and reset (Ctrl-C to skip)... ")
            reply = check_version(port)
            print(f"firmware answered `version`:\n{reply}")
        except (KeyboardInterrupt, EOFError):
            print()
        except LinkError as exc:
            print(f"warning: {exc}", file=sys.stderr)
    else:
        print(f"then check it with: fusegrasp flash --version-only --port {port}")
    return 0
