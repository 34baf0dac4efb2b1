"""Device links: radar serial ports (and, later, the arm and the camera), opened by URL or discovered.

``fusegrasp.links.discovery`` finds the radar board's CLI and data ports by USB VID:PID;
``fusegrasp.links.errors`` holds the error hierarchy every link shares.
"""
from .errors import DeviceNotFound, LinkError, LinkIOError, LinkTimeout, OpenFailed

__all__ = ["LinkError", "DeviceNotFound", "OpenFailed", "LinkIOError", "LinkTimeout"]
