"""The IWR6843 limits table (``iwr6843_limits.toml``) for the host and the firmware.

The same TOML file is the single source of the limits: host config validation reads it here, and
``python -m fusegrasp.config.limits --c-header OUT.h`` writes the C header the firmware compiles in.
"""
from __future__ import annotations

import argparse
import sys
import tomllib
from functools import lru_cache
from pathlib import Path

LIMITS_PATH = Path(__file__).with_name("iwr6843_limits.toml")


@lru_cache(maxsize=None)
def load_limits(path: str | None = None) -> dict:
    """Return the limits table as nested dicts (sections -> key -> value)."""
    with open(path or LIMITS_PATH, "rb") as fh:
        return tomllib.load(fh)


def c_header(limits: dict | None = None) -> str:
    """Render the limits as ``#define IWR6843_<SECTION>_<KEY>`` lines (lists become arrays)."""
    limits = limits or load_limits()
    out = [
        "/* Generated from host/fusegrasp/config/iwr6843_limits.toml by",
        " * `python -m fusegrasp.config.limits --c-header`. Do not edit. */",
        "#ifndef IWR6843_LIMITS_H",
        "#define IWR6843_LIMITS_H",
        "",
    ]
    for section, table in limits.items():
        for key, value in table.items():
            name = f"IWR6843_{section}_{key}".upper()
            if isinstance(value, list):
                out.append(f"#define {name}_COUNT {len(value)}")
                out.append(f"#define {name} {{ {', '.join(str(v) + 'u' for v in value)} }}")
            elif isinstance(value, float):
                out.append(f"#define {name} ({value!r})")   # double: exact as written in the table
            else:
                out.append(f"#define {name} ({value})")
    out += ["", "#endif /* IWR6843_LIMITS_H */", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--c-header", metavar="OUT", help="write the C header to OUT ('-' for stdout)")
    args = ap.parse_args(argv)
    if args.c_header:
        text = c_header()
        if args.c_header == "-":
            sys.stdout.write(text)
        else:
            Path(args.c_header).parent.mkdir(parents=True, exist_ok=True)
            Path(args.c_header).write_text(text)
        return 0
    ap.print_help()
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
