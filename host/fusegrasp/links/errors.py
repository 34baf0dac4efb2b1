"""Errors of every device link (radar serial ports, the ROM bootloader, later the arm and the camera).

Few and meaningful, after pyserial's and python-can's designs: one root, one child per way a link fails.
Bad arguments (an unknown URL scheme, a negative timeout) stay ``ValueError``.

::

    LinkError
     ├── DeviceNotFound      nothing matching is plugged in / the path does not exist
     ├── OpenFailed          it exists but cannot be opened (busy, permission denied)
     ├── LinkIOError         a read or write failed, or the peer answered nonsense
     └── LinkTimeout         the peer did not answer in time (also a ``TimeoutError``)
"""
from __future__ import annotations

__all__ = ["LinkError", "DeviceNotFound", "OpenFailed", "LinkIOError", "LinkTimeout"]


class LinkError(Exception):
    """Root of all link errors."""


class DeviceNotFound(LinkError):
    """No device matches (not plugged in, wrong path, or more than one candidate to choose from)."""


class OpenFailed(LinkError):
    """The device exists but could not be opened (busy, permission denied, refused settings)."""


class LinkIOError(LinkError):
    """A read or write failed, or the peer's answer could not be understood."""


class LinkTimeout(LinkError, TimeoutError):
    """The peer did not answer within the allowed time."""
