"""This process's resident memory, as the host's 400 MB budget counts it.

The peak is ``VmHWM`` of /proc/self/status, which starts afresh at exec: ``getrusage``'s ``ru_maxrss``
carries a larger parent's peak across fork and exec (a run started by a 1 GB test process reports 1 GB),
so it is used only where /proc is missing.
"""
from __future__ import annotations

import resource

__all__ = ["peak_rss_mb", "rss_mb"]


def _status_kib(key: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def peak_rss_mb() -> float:
    """Peak resident memory of this process image (MB)."""
    kib = _status_kib("VmHWM")
    return (kib if kib is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024.0


def rss_mb() -> float:
    """Resident memory now (MB; the peak where /proc is missing)."""
    kib = _status_kib("VmRSS")
    return kib / 1024.0 if kib is not None else peak_rss_mb()
