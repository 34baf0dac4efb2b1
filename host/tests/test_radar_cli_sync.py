"""RadarLink.sync_prompt against a CLI whose UART drops the first byte the host sends (what QEMU's
PL011 does to a byte that arrives before the firmware enables its FIFO, and a board that is still
booting does to the start of a line)."""
from __future__ import annotations

import pytest

from fusegrasp.links.errors import LinkTimeout
from fusegrasp.links.radar import PROMPT, RadarLink


class DroppingCli:
    """A pyserial-like CLI port: the demo CLI's echo / "Skipped" / unknown-command replies, with the
    first ``drop`` bytes written lost."""

    def __init__(self, drop: int):
        self.drop, self.timeout = drop, 0.0
        self.out, self.line = bytearray(b"banner\r\n" + PROMPT), bytearray()

    def write(self, data: bytes) -> int:
        for b in data:
            if self.drop:
                self.drop -= 1
                continue
            if b in b"\r\n":
                self._line(self.line.decode())
                self.line.clear()
            else:
                self.line.append(b)
        return len(data)

    def _line(self, line: str) -> None:
        if line:
            reply = "Skipped" if line.startswith("%") else f"'{line.split()[0]}' is not recognized as a CLI command"
            self.out += f"{line}\r\n{reply}\r\n".encode()
        self.out += PROMPT

    def read(self, n: int = 1) -> bytes:
        chunk = bytes(self.out[:n])
        del self.out[:n]
        return chunk

    def flush(self) -> None:
        pass

    def reset_input_buffer(self) -> None:
        self.out.clear()


@pytest.mark.parametrize("drop", [0, 1])
def test_sync_survives_a_dropped_first_byte(drop):
    cli = DroppingCli(drop)
    link = RadarLink(cli, None, cli_name="fake-cli", data_name="fake-data")
    link.sync_prompt(timeout_s=1.0)
    link.sync_prompt(timeout_s=1.0)          # and the next one, numbered on
    assert link._syncs == 2 and not cli.out


def test_sync_names_the_port_when_no_prompt_follows():
    cli = DroppingCli(0)
    cli._line = lambda line: None            # a port that never answers
    link = RadarLink(cli, None, cli_name="fake-cli", data_name="fake-data")
    with pytest.raises(LinkTimeout, match="fake-cli.*%sync 1"):
        link.sync_prompt(timeout_s=0.3)


def test_sync_sends_again_when_the_whole_line_is_lost():
    cli = DroppingCli(len(b"\r\n%sync 1\r\n"))   # a board still booting: the first line never arrives
    link = RadarLink(cli, None, cli_name="fake-cli", data_name="fake-data")
    link.sync_prompt(timeout_s=2.0, resend_after_s=0.2)
    assert link._syncs == 2 and not cli.out
    link.command("%sync by hand")                 # the next reply is read cleanly after it
    assert not cli.out


def test_sync_gives_up_after_its_timeout_naming_every_line_sent():
    cli = DroppingCli(10_000)                     # nothing ever arrives
    cli.out.clear()
    link = RadarLink(cli, None, cli_name="fake-cli", data_name="fake-data")
    with pytest.raises(LinkTimeout, match=r"fake-cli.*within 1\.0 s.*'%sync 1' \(sent again up to '%sync [3-9]'\)"):
        link.sync_prompt(timeout_s=1.0, resend_after_s=0.2)
