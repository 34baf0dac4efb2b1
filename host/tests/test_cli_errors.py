"""Every ``fusegrasp`` subcommand, found from the parser, refuses bad paths, unwritable outputs and corrupt
inputs with a non-zero exit code and one line on stderr, never a traceback; and the failures a user can
cause deeper down (links, short payloads, bad options) end the same way."""
from __future__ import annotations

import argparse

import numpy as np
import pytest

from fusegrasp.cli import build_parser, main
from fusegrasp.models import MODELS_DIR
from fusegrasp.cliargs import INPUT_TYPES, OUTPUT_TYPES, PATH_TYPES, input_dir, input_file, output_dir

#: a path no one can write under, root included (sysfs refuses new files)
UNWRITABLE = "/sys/fusegrasp-test/out"
CORRUPT = "not a valid file ]]] {\n"     # text, so each loader's own parse error is reached


def _leaves(parser: argparse.ArgumentParser, words=()):
    """(command words, parser) of every leaf subcommand."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield words, parser
        return
    for name, p in subs[0].choices.items():
        yield from _leaves(p, words + (name,))


LEAVES = list(_leaves(build_parser()))


def _cases():
    for words, p in LEAVES:
        for a in p._actions:
            kinds = (("missing", "wrong kind") if a.type in INPUT_TYPES else
                     ("unwritable", "wrong kind", "under a file") if a.type in OUTPUT_TYPES else ())
            for kind in kinds:
                yield pytest.param(words, a.dest, kind, id=f"{' '.join(words)}-{a.dest}-{kind}")


def _files(tmp_path):
    corrupt = tmp_path / "corrupt.bin"
    corrupt.write_text(CORRUPT)
    folder = tmp_path / "folder"
    folder.mkdir(exist_ok=True)
    return corrupt, folder


def _value(action, kind, tmp_path):
    """The bad value of ``kind`` for a path argument."""
    corrupt, folder = _files(tmp_path)
    is_dir = action.type in (input_dir, output_dir)
    return str({"missing": tmp_path / "missing" / "x.bin",
                "wrong kind": corrupt if is_dir else folder,
                "unwritable": UNWRITABLE,
                "under a file": corrupt / "out"}[kind])


def _argv(words, parser, values: dict, tmp_path):
    """``words`` with the arguments of ``values`` (dest -> value) set; every other required argument gets
    a plausible value (a path an existing file or a folder to write into, a choice its first), so the
    command gets past argparse to the value under test."""
    corrupt, folder = _files(tmp_path)
    argv = list(words)
    for a in parser._actions:
        if a.dest in values:
            v = values[a.dest]
        elif a.required or (not a.option_strings and a.nargs is None):
            v = (str(folder) if a.type in (input_dir, output_dir) else str(corrupt) if a.type is input_file else
                 str(tmp_path / f"out-{a.dest}") if a.type in OUTPUT_TYPES else a.choices[0] if a.choices else "1")
        else:
            continue
        argv += [a.option_strings[0], v] if a.option_strings else [v]
    return argv


def run_cli(argv, capsys) -> tuple[int, str]:
    """``main(argv)`` in-process: its exit code and stderr (a SystemExit's message counts as stderr)."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc, text = (1, str(exc.code)) if isinstance(exc.code, str) else (exc.code, "")
        err = capsys.readouterr().err + text
    else:
        err = capsys.readouterr().err
    return rc, err


def assert_one_line_error(rc, err, *must_name):
    assert rc not in (0, None), err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "error:" in err, err
    for s in must_name:
        assert s in err, (s, err)


def test_every_subcommand_has_checked_paths():
    """A new subcommand is covered only through the path types: every leaf must use them."""
    names = {" ".join(w) for w, _ in LEAVES}
    assert {"config", "image", "calibrate", "depth", "simulate", "metaimage", "flash", "emulate", "record",
            "dataset generate", "dataset check"} <= names
    untyped = [n for w, p in LEAVES if not any(a.type in PATH_TYPES for a in p._actions) for n in [" ".join(w)]]
    assert not untyped


@pytest.mark.parametrize("words,dest,kind", list(_cases()))
def test_bad_paths_end_in_one_line(words, dest, kind, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)              # defaults such as out/image land in the test's folder
    parser = dict(LEAVES)[words]
    action = next(a for a in parser._actions if a.dest == dest)
    value = _value(action, kind, tmp_path)
    rc, err = run_cli(_argv(words, parser, {dest: value}, tmp_path), capsys)
    assert_one_line_error(rc, err, value)


@pytest.mark.parametrize("words", [w for w, p in LEAVES if any(a.type in INPUT_TYPES for a in p._actions)],
                         ids=" ".join)
def test_corrupt_inputs_end_in_one_line(words, tmp_path, capsys, monkeypatch):
    """Every input of the subcommand is a corrupt file (a file input) or an empty folder (a folder input):
    whichever the command reads first is refused, and the message names it."""
    monkeypatch.chdir(tmp_path)
    corrupt, folder = _files(tmp_path)
    parser = dict(LEAVES)[words]
    values = {a.dest: str(folder if a.type is input_dir else corrupt) for a in parser._actions if a.type in INPUT_TYPES}
    rc, err = run_cli(_argv(words, parser, values, tmp_path), capsys)
    assert_one_line_error(rc, err)
    assert str(corrupt) in err or str(folder) in err, err


#: inputs each case also gives a good file, so the command reaches the one under test (the meta image
#: builder asks for the BSS before it reads the MSS; a model is checked against its manifest)
COMPANIONS = {("metaimage", "mss"): ("bss",), ("metaimage", "bss"): ("mss",), ("metaimage", "dss"): ("mss", "bss"),
              ("depth", "model"): ("manifest",), ("material", "model"): ("manifest",)}


def _good_input(dest: str, tmp_path, under_test: str) -> str:
    """A well-formed file for the input ``dest`` (an empty session, the default TOML or .cfg, a synthetic
    ELF / RPRC / meta image, a manifest naming ``under_test``), so the command gets past it."""
    import json
    from pathlib import Path

    from fusegrasp.config import default_config, dumps_config, write_cfg
    from fusegrasp.session import SessionWriter
    from fusegrasp.flash.fixtures import synthetic_bss, synthetic_image, synthetic_mss_elf

    p = tmp_path / f"good-{dest}"
    if dest in ("session", "capture", "background"):
        with SessionWriter(p, default_config()):
            pass
    elif dest == "config":
        p.write_text(dumps_config(default_config()))
    elif dest in ("cfg", "read_cfg"):
        write_cfg(default_config(), p)
    elif dest in ("mss", "bss", "image"):
        p.write_bytes({"mss": synthetic_mss_elf, "bss": synthetic_bss, "image": synthetic_image}[dest]())
    elif dest == "manifest":
        shipped = MODELS_DIR / "fusegrasp.json"
        m = json.loads(shipped.read_text())
        m["onnx"] = Path(under_test).name
        p.write_text(json.dumps(m))
    else:
        raise AssertionError(f"no good stand-in for input {dest!r}: add one")
    return str(p)


def _input_cases():
    for words, p in LEAVES:
        for a in p._actions:
            if a.type in INPUT_TYPES:
                yield pytest.param(words, a.dest, id=f"{' '.join(words)}-{a.dest}")


@pytest.mark.parametrize("words,dest", list(_input_cases()))
def test_each_corrupt_input_is_named(words, dest, tmp_path, capsys, monkeypatch):
    """One input at a time is corrupt (a file of garbage, or a folder holding only garbage), every other
    input the command needs is good: the command refuses it in one line that names that very file."""
    monkeypatch.chdir(tmp_path)
    parser = dict(LEAVES)[words]
    action = next(a for a in parser._actions if a.dest == dest)
    if action.type is input_dir:
        bad = tmp_path / f"corrupt-{dest}"
        bad.mkdir()
        (bad / "scene1").write_text(CORRUPT)
    else:
        bad = tmp_path / f"corrupt-{dest}.bin"
        bad.write_text(CORRUPT)
    values = {dest: str(bad)}
    needed = [a.dest for a in parser._actions if a.type is input_file and a.dest != dest
              and (a.required or (not a.option_strings and a.nargs is None))]
    for other in needed + list(COMPANIONS.get((words[0], dest), ())):
        values[other] = _good_input(other, tmp_path, str(bad))
    rc, err = run_cli(_argv(words, parser, values, tmp_path), capsys)
    assert_one_line_error(rc, err, str(bad))


def test_argument_errors_are_one_line(capsys):
    for argv in (["record", "--frames", "-5"], ["simulate", "--latency-ms", "nan"], ["flash", "--retries", "x"],
                 ["metaimage", "--shmem-alloc", "0xZZ"], ["nosuchcommand"]):
        rc, err = run_cli(argv, capsys)
        assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, (argv, err)
    rc, err = run_cli(["record", "--frames", "-5"], capsys)
    assert "--frames: -5: expected a whole number >= 1" in err


def test_calibrate_checks_its_output_before_computing(tmp_path, capsys, monkeypatch):
    """An unwritable --out is refused before the session is even read (no minutes of work lost)."""
    from fusegrasp.radar import calibrate_scan

    def never(*a, **k):
        raise AssertionError("calibrated although the output cannot be written")

    monkeypatch.setattr(calibrate_scan, "calibrate_session", never)
    (tmp_path / "s.mcap").write_text(CORRUPT)
    for out in (UNWRITABLE, str(tmp_path)):
        rc, err = run_cli(["calibrate", str(tmp_path / "s.mcap"), "--out", out], capsys)
        assert_one_line_error(rc, err, out, "--out")


def test_an_os_error_during_the_work_is_one_line(tmp_path, capsys, monkeypatch):
    """An OSError the checks could not foresee (the disk fills, a file vanishes) names its path."""
    from fusegrasp import cli

    def full(args):
        raise OSError(28, "No space left on device", str(tmp_path / "x.json"))

    monkeypatch.setattr(cli, "_cmd_config", full)
    rc, err = run_cli(["config"], capsys)
    assert_one_line_error(rc, err, "x.json: No space left on device")
    assert rc == 2


def test_link_errors_are_one_line(tmp_path, capsys):
    """A refused connection (nothing listens on the port) and an unknown CAN interface: exit 1, one line."""
    import socket

    with socket.socket() as s:               # a free loopback port, closed again: connecting is refused
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"socket://127.0.0.1:{port}"
    rc, err = run_cli(["record", "--radar", f"{url},{url}", "--out", str(tmp_path / "r.mcap"), "--frames", "3"],
                      capsys)
    assert_one_line_error(rc, err, url)
    assert rc == 1
    rc, err = run_cli(["record", "--arm", "nosuchbus:can0", "--out", str(tmp_path / "r.mcap"), "--frames", "3"],
                      capsys)
    assert_one_line_error(rc, err, "nosuchbus")
    assert rc == 1


class _LosingRadar:
    """A radar link whose data port delivers ``good`` frames, then fails as an unplugged port does."""

    data_name = "fake-data"

    def __init__(self, good: int):
        from types import SimpleNamespace

        self.good = good
        self.stats = SimpleNamespace(frames=0, missing_frames=0, duplicate_frames=0, dropped_bytes=0,
                                     corrupt_frames=0, gaps=[])

    def reset_stream(self):
        pass

    def configure(self, lines):
        pass

    def command(self, *a, **k):
        pass

    def read(self, timeout):
        from types import SimpleNamespace

        from fusegrasp.links.errors import LinkIOError

        if self.stats.frames >= self.good:
            raise LinkIOError(f"{self.data_name}: read failed: device disconnected")
        self.stats.frames += 1
        return [SimpleNamespace(wire=b"frame %d" % self.stats.frames, host_time_s=float(self.stats.frames),
                                device_time_s=0.0)]

    def close(self):
        pass


def test_a_data_port_lost_mid_record_keeps_the_session(tmp_path, capsys, monkeypatch):
    from fusegrasp.links import radar as radar_mod
    from fusegrasp.session import open_session

    monkeypatch.setattr(radar_mod, "open_radar", lambda url: _LosingRadar(5))
    out = tmp_path / "r.mcap"
    rc, err = run_cli(["record", "--radar", "a,b", "--out", str(out), "--frames", "100"], capsys)
    assert_one_line_error(rc, err, "device disconnected", str(out))
    assert rc == 1
    assert len(open_session(out).radar_messages()) == 5


def test_short_pose_and_adc_payloads_are_session_errors(tmp_path, capsys):
    from fusegrasp.config import default_config
    from fusegrasp.session import TOPIC_ADC, TOPIC_POSE, SessionError, SessionWriter, open_session

    path = tmp_path / "s.mcap"
    with SessionWriter(path, default_config()) as w:
        w.write_pose(0, 0.0, 0.0, (0.0, 0.0, 0.4), (1.0, 0.0, 0.0, 0.0))
        w._write(TOPIC_POSE, b"\x01\x02\x03", 1, 1)
        w.write_adc_frame(np.zeros((2, 4, 8), np.complex64), 0, 0, 200_000_000, 0.0)
        w._write(TOPIC_ADC, b"\x00" * 10, 2, 2)
    s = open_session(path)
    with pytest.raises(SessionError, match=r"/arm/pose message 1 is 3 bytes, shorter than the \d+ of a pose"):
        s.poses()
    with pytest.raises(SessionError, match=r"message 1 is 10 bytes, shorter than the \d+ of an ADC frame header"):
        list(s.adc_frames())
    rc, err = run_cli(["image", str(path), "--out", str(tmp_path / "img")], capsys)
    assert_one_line_error(rc, err, str(path))


BAD_RASTERS = ((["--nx", "1"], "scan.nx"), (["--nx", "0"], "scan.nx"), (["--nx", "-5"], "scan.nx"),
               (["--passes", "0"], "scan.passes"), (["--passes", "-1"], "scan.passes"),
               (["--passes", "100000"], "scan.passes"), (["--nx", "100000"], "scan.nx"))


def test_simulate_refuses_rasters_every_other_command_would(tmp_path, capsys):
    out = tmp_path / "s.mcap"
    for opts, key in BAD_RASTERS:
        rc, err = run_cli(["simulate", "--out", str(out), *opts], capsys)
        assert_one_line_error(rc, err, key)
        assert not out.exists()


def test_emulate_refuses_the_same_rasters(capsys):
    """The emulator simulates its scan from the same options: refused before anything is simulated or served."""
    for opts, key in BAD_RASTERS:
        rc, err = run_cli(["emulate", "--scene", "point", *opts], capsys)
        assert_one_line_error(rc, err, key)


def test_record_refuses_bad_limits(tmp_path):
    from fusegrasp.config import default_config
    from fusegrasp.record import record

    for kw, match in (({"frames": -5}, "frames=-5"), ({"frames": 0}, "frames=0"), ({"frames": 2.5}, "frames=2.5"),
                      ({"duration_s": float("nan")}, "duration_s=nan"), ({"duration_s": 0}, "duration_s=0"),
                      ({"stall_timeout_s": -1.0}, "stall_timeout_s"), ({"scan_tail_s": float("inf")}, "scan_tail_s")):
        with pytest.raises(ValueError, match=match):
            record(tmp_path / "r.mcap", default_config(), **kw)
        assert not (tmp_path / "r.mcap").exists()


def test_an_output_in_folders_still_to_make_is_written(tmp_path):
    """The checks refuse only what cannot work: an output whose folders do not exist yet is made."""
    out = tmp_path / "new" / "dir" / "a.cfg"
    assert main(["config", "--write-cfg", str(out)]) == 0
    assert "profileCfg" in out.read_text()
    assert main(["config", "--read-cfg", str(out)]) == 0


def test_metaimage_header_words_out_of_range_are_one_line(tmp_path, capsys):
    """A shMemAlloc that does not fit the header's 32-bit word is refused by name, and nothing is written."""
    mss, bss = _good_input("mss", tmp_path, ""), _good_input("bss", tmp_path, "")
    out = tmp_path / "img.bin"
    for word in ("0x1FFFFFFFF", "-1"):
        rc, err = run_cli(["metaimage", "--mss", mss, "--bss", bss, "--shmem-alloc", word, "--out", str(out)], capsys)
        assert_one_line_error(rc, err, "shMemAlloc", "is not a 32-bit header word")
        assert rc == 2 and not out.exists()
    assert main(["metaimage", "--mss", mss, "--bss", bss, "--out", str(out)]) == 0 and out.exists()
