"""The documented tables of every bounded number in the settings files, made from the checks themselves.

    python -m fusegrasp.config.limits_doc                                 # print the tables (Markdown)
    python -m fusegrasp.config.limits_doc --write docs/configuration.md   # replace them in the doc
    python -m fusegrasp.config.limits_doc --check docs/configuration.md   # exit 1 if the doc differs

The tables come from :data:`~fusegrasp.config.validate.FIELD_LIMITS` (TOML configuration), the
``.cfg`` reader's index and argument bounds (:mod:`fusegrasp.config.ticfg`) and
:func:`~fusegrasp.radar.calibration.calibration_limits` (calibration JSON), with every bound that
names the IWR6843 limits table resolved to its figure. In the doc they sit between
``<!-- limits:NAME -->`` and ``<!-- /limits:NAME -->`` markers, so the doc cannot drift from the code.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Callable

from .limits import load_limits

_HEADER = ["| field | min | max | unit | bounds from |", "|---|---|---|---|---|"]


def _fig(value: float) -> str:
    return "unbounded" if math.isinf(value) else f"{value:g}"


def _row(key: str, lo: float, hi: float, unit: str, source: str) -> str:
    return f"| `{key}` | {_fig(lo)} | {_fig(hi)} | {unit} | {source} |"


def config_table() -> str:
    """Every numeric field of the TOML configuration: its bounds, resolved, and where they come from."""
    from .load import default_config
    from .schema import config_to_dict
    from .validate import FIELD_LIMITS, _bound

    lim = load_limits()
    defaults = config_to_dict(default_config())
    rows = []
    for key, (lo_spec, hi_spec, unit) in FIELD_LIMITS.items():
        lo, lo_src = _bound(lim, lo_spec, min)
        hi, hi_src = _bound(lim, hi_spec, max)
        sources = [s for s in dict.fromkeys((lo_src, hi_src)) if s]
        source = "IWR6843 limits: " + ", ".join(sources) if sources else "project limit"
        section, name = key.split(".")
        each = "[i]" if isinstance(defaults[section][name], list) else ""    # a tuple: each element
        rows.append(_row(key + each, lo, hi, unit, source))
    return "\n".join(_HEADER + rows)


def cfg_table() -> str:
    """The bounds the ``.cfg`` reader checks before a value reaches the configuration."""
    from .ticfg import COMP_BIAS_MAX_M, COMP_GAIN_MAX

    lim = load_limits()
    chirp_max, profile_max = lim["frame"]["chirp_index_max"], lim["chirp"]["profile_id_max"]
    rows = [
        _row("chirpCfg startIdx, endIdx", 0, chirp_max, "", "IWR6843 limits: frame.chirp_index_max"),
        _row("frameCfg chirpStartIdx, chirpEndIdx", 0, chirp_max, "", "IWR6843 limits: frame.chirp_index_max"),
        _row("profileCfg, chirpCfg profileId", 0, profile_max, "", "IWR6843 limits: chirp.profile_id_max"),
        _row("compRangeBiasAndRxChanPhase rangeBias", -COMP_BIAS_MAX_M, COMP_BIAS_MAX_M, "m", "firmware CLI (firmware/core/cli.c)"),
        _row("compRangeBiasAndRxChanPhase re, im", -COMP_GAIN_MAX, COMP_GAIN_MAX, "", "Q15 range"),
    ]
    return "\n".join(_HEADER + rows)


def calibration_table() -> str:
    """Every number of a calibration JSON file."""
    from fusegrasp.radar.calibration import calibration_limits

    rows = [_row(key, lo, hi, unit, source) for key, (lo, hi, unit, source) in calibration_limits().items()]
    return "\n".join(_HEADER + rows)


TABLES: dict[str, Callable[[], str]] = {"config": config_table, "cfg": cfg_table, "calibration": calibration_table}


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- limits:{name} -->\n)(.*?)(<!-- /limits:{name} -->)", re.S)


def render(doc: str) -> str:
    """``doc`` with each marked table replaced by the one made from the code; a missing marker pair
    is a ValueError naming it."""
    for name, table in TABLES.items():
        pattern = _pattern(name)
        if not pattern.search(doc):
            raise ValueError(f"no <!-- limits:{name} --> ... <!-- /limits:{name} --> block")
        doc = pattern.sub(lambda m, t=table(): m.group(1) + t + "\n" + m.group(3), doc, count=1)
    return doc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--write", metavar="DOC", help="replace the marked tables in DOC")
    group.add_argument("--check", metavar="DOC", help="exit 1 if the marked tables in DOC differ from the code")
    args = ap.parse_args(argv)
    path = args.write or args.check
    if not path:
        for name, table in TABLES.items():
            print(f"<!-- limits:{name} -->\n{table()}\n<!-- /limits:{name} -->\n")
        return 0
    try:
        doc = Path(path).read_text(encoding="utf-8")
        new = render(doc)
    except (OSError, ValueError) as exc:   # ValueError: not UTF-8, or a marker missing
        print(f"error: {path}: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if new != doc:
            print(f"{path}: the limits tables differ from the code; run "
                  f"`python -m fusegrasp.config.limits_doc --write {path}`", file=sys.stderr)
            return 1
        return 0
    Path(path).write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
