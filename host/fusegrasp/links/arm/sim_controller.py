"""What the simulated arm and gripper share: a CAN device with a loop that acts (servo, status) and a loop
that listens for its command frames, decoded with the DBC."""
from __future__ import annotations

import threading

from .codec import load_dbc

__all__ = ["SimController"]


class SimController:
    """``start()`` runs ``run`` and the listener on daemon threads; ``close()`` ends both and shuts the bus.
    A command frame of one of ``commands`` goes to :meth:`on_command` decoded; one that does not decode (the
    wrong length) is ignored and counted in ``bad_frames``, as a controller would."""

    commands: tuple[int, ...] = ()

    def __init__(self, bus, name: str, run):
        self.bus = bus
        self.bad_frames = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=run, daemon=True, name=f"{name}-run"),
                         threading.Thread(target=self._listen, daemon=True, name=f"{name}-listen")]

    def start(self):
        for t in self._threads:
            t.start()
        return self

    def on_command(self, frame_id: int, sig: dict) -> None:
        raise NotImplementedError

    def _listen(self) -> None:
        db = load_dbc()
        while not self._stop.is_set():
            msg = self.bus.recv(0.05)
            if msg is None or msg.arbitration_id not in self.commands:
                continue
            try:
                sig = db.decode_message(msg.arbitration_id, bytes(msg.data), decode_choices=False)
            except Exception:                      # a frame of the wrong length: ignored, as a controller would
                self.bad_frames += 1
                continue
            self.on_command(msg.arbitration_id, sig)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            if t.is_alive():
                t.join(1.0)
        self.bus.shutdown()
