"""``fusegrasp`` command line: one entry point, one subcommand per job.

Subcommands import their modules lazily, so a missing optional dependency only fails the command that
needs it. Arguments are checked as the command line is read (:mod:`fusegrasp.cliargs`: paths exist or
can be written, numbers are in range); a failure a user can cause (bad input, a path, a link) ends the
command with a one-line ``error:`` message on stderr and a non-zero exit code, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import logging
import struct
import sys
from pathlib import Path

from .cliargs import error_message, finite_float, input_file, output_dir, output_file

log = logging.getLogger("fusegrasp")

EXIT_LINK = 1     # a device link failed (the board, the arm, a port)
EXIT_INPUT = 2    # bad input: arguments, files, paths


def _cmd_config(args) -> int:
    from .config import default_config, dumps_config, load_config, write_cfg

    cfg = load_config(args.config) if args.config else default_config()
    if args.write_cfg:
        write_cfg(cfg, _made_parent(args.write_cfg))
        print(f"wrote {args.write_cfg}")
    if args.read_cfg:
        from .config import read_cfg

        parsed = read_cfg(args.read_cfg, base=cfg)
        for lineno, cmd in parsed.ignored:
            print(f"warning: {args.read_cfg}:{lineno}: {cmd} is a demo detection command; ignored", file=sys.stderr)
        cfg = parsed.config
    if args.summary or not (args.write_cfg or args.read_cfg):
        from .config import derive

        d = derive(cfg)
        print(dumps_config(cfg) if args.dump else "", end="")
        print(f"band {d.freqs_hz[0] / 1e9:.3f}-{d.freqs_hz[-1] / 1e9:.3f} GHz (B = {d.bandwidth_hz / 1e9:.2f} GHz, "
              f"centre {d.centre_freq_hz / 1e9:.3f} GHz), range bin {d.range_resolution_m * 100:.2f} cm")
        print(f"aperture {cfg.scan.nx} x {d.ny} at {d.dx_m * 1e3:.3f} x {d.channel_pitch_m * 1e3:.3f} mm = "
              f"{d.aperture_size_m[0] * 100:.1f} x {d.aperture_size_m[1] * 100:.1f} cm, z0 {cfg.scan.z0_m} m, "
              f"resolution {d.cross_range_resolution_m()[0] * 1e3:.1f} x {d.cross_range_resolution_m()[1] * 1e3:.1f} mm")
        g0, g1 = d.gate_range_m
        print(f"gate bins {cfg.gate.first_bin}..{cfg.gate.first_bin + cfg.gate.num_bins - 1} ({g0:.2f}-{g1:.2f} m); "
              f"frame {d.frame_bytes} B, link load {100 * d.link_load:.1f}% of {cfg.link.data_baud} baud "
              f"(max {d.max_gate_bins()} bins)")
        print(f"scan speed {d.scan_speed_m_s * 1e3:.1f} mm/s, about {d.scan_duration_s:.1f} s")
        cam, dflt = cfg.camera, type(cfg.camera)()
        unset = [k for k in ("position_m", "rpy_deg") if getattr(cam, k) == getattr(dflt, k)]
        note = f" ({' and '.join(unset)} the default: no hand-eye calibration given)" if unset else ""
        print(f"camera mount {[round(v * 1e3, 1) for v in cam.position_m]} mm, rpy {list(cam.rpy_deg)} deg{note}")
    return 0


def _made_parent(path) -> Path:
    """``path`` with its folder created (an ``output_file`` argument may name a folder still to make)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def _load_calibration(path):
    if not path:
        return None
    from .config import ConfigError
    from .radar.calibration import load_calibration

    try:
        return load_calibration(path)
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None


def _cmd_image(args) -> int:
    import numpy as np

    from .figures import save_radar_image
    from .radar.imaging import image_session
    from .session import open_session

    session = open_session(args.session)
    cal = _load_calibration(args.calibration)
    bg = open_session(args.background) if args.background else None
    imgs = image_session(session, calibration=cal, background=bg, method=args.pose,
                         latency_s=args.latency_ms * 1e-3 if args.latency_ms is not None else None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.session).stem
    ws = session.config.workspace
    extent = (-ws.table_size_m[0] / 2, ws.table_size_m[0] / 2, -ws.table_size_m[1] / 2, ws.table_size_m[1] / 2)
    for name, img in (("raw", imgs.raw), ("calibrated", imgs.calibrated), ("cancelled", imgs.cancelled)):
        if img is None:
            continue
        np.save(out / f"{stem}_{name}.npy", img.image)
        np.savez(out / f"{stem}_{name}_grid.npz", x_m=img.x_m, y_m=img.y_m, z0_m=img.z0_m)
        save_radar_image(img, out / f"{stem}_{name}.png", title=f"{stem}: {name}", extent_m=extent)
        print(f"wrote {out / f'{stem}_{name}.png'} and .npy ({img.image.shape[1]} x {img.image.shape[0]} px)")
    return 0


def _cmd_calibrate(args) -> int:
    from .radar.calibrate_scan import calibrate_session
    from .session import open_session

    session = open_session(args.session)
    bg = open_session(args.background) if args.background else None
    rcs = args.reflector_rcs
    try:
        if args.reflector_edge is not None:
            from .radar.full_scale import reflector_rcs

            rcs = reflector_rcs(args.reflector_edge, session.config)
        result = calibrate_session(session, target_m=args.target, estimate_delay=not args.no_latency, background=bg,
                                   reflector_rcs_m2=rcs)
    except ValueError as exc:
        raise SystemExit(f"error: calibrating {args.session}: {exc}") from None
    _made_parent(args.out).write_text(json.dumps(result.params.to_dict(), indent=1))
    print(result.summary())
    print(result.params.comp_line(session.config.chirp.tx_order))
    print(f"wrote {args.out}")
    if result.full_scale_error:
        print(f"error: {args.session}: radar full scale not measured: {result.full_scale_error} (the channel "
              f"calibration in {args.out} is complete)", file=sys.stderr)
        return 1
    return 0


def _cmd_depth(args) -> int:
    import numpy as np

    from .figures import save_depth_completion
    from .infer import load_depth_model
    from .infer.complete import complete_session
    from .session import open_session

    scan = open_session(args.session)
    cap = open_session(args.capture) if args.capture else None
    bg = open_session(args.background) if args.background else None
    cal = _load_calibration(args.calibration)
    if args.model is None:
        from .models import shipped_model

        args.model = str(shipped_model("fusegrasp"))
    model = load_depth_model(args.model, args.manifest)
    if "radar" in model.input_names:
        from .radar.full_scale import full_scale_for

        if cal is None:
            raise ValueError(f"{args.model} takes the radar: give --calibration (channels and the radar full "
                             "scale, from `fusegrasp calibrate --reflector-edge`)")

        try:
            full_scale_for(cal, scan.config)
        except ValueError as exc:
            raise ValueError(f"{args.calibration}: {exc}") from None
    c = complete_session(scan, cal, model, capture_session=cap, index=args.frame, background=bg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.save(out / "depth_m.npy", c.depth_m)
    np.savez_compressed(out / "inputs.npz", K=c.capture.K, R_wc=c.capture.R_wc, position_m=c.capture.position_m,
                        **{k: v for k, v in c.inputs.items()})
    radar = c.inputs["radar"][0] if "radar" in model.input_names else None
    fig = save_depth_completion(c.capture.rgb, radar, c.capture.depth_m, c.depth_m, out / "depth.png",
                                title=f"{Path(args.capture or args.session).name} frame {c.capture.frame_number}: "
                                      f"{Path(args.model).name}")
    raw_share = float(np.mean(c.capture.depth_m > 0))
    print(f"completed frame {c.capture.frame_number} (camera at {np.round(c.capture.position_m, 3).tolist()} m): "
          f"raw depth on {100 * raw_share:.0f}% of pixels, radar on {100 * c.radar_valid_share:.0f}% of the view; "
          f"depth {np.percentile(c.depth_m, 1):.3f}-{np.percentile(c.depth_m, 99):.3f} m")
    print(f"wrote {out / 'depth_m.npy'}, {out / 'inputs.npz'} and {fig}")
    return 0


def _cmd_material(args) -> int:
    from .config import load_config
    from .infer import load_depth_model
    from .material import load_material_model
    from .material.pipeline import identify_session, overlay_png
    from .models import shipped_model
    from .session import open_session

    scan = open_session(args.session)
    cap = open_session(args.capture) if args.capture else None
    bg = open_session(args.background) if args.background else None
    cfg = load_config(args.config) if args.config else scan.config
    model_path = args.model or str(shipped_model("material_radar_rgb"))
    model = load_material_model(model_path, args.manifest)
    # the shipped depth model: the material models' features were computed on its completions
    depth_model = load_depth_model(str(shipped_model("fusegrasp")))
    cal = _load_calibration(args.calibration)
    if cal is None:
        raise ValueError("the material step reads calibrated reflectivity: give --calibration (channels and the radar "
                         "full scale, from `fusegrasp calibrate --reflector-edge`)")
    from .radar.full_scale import full_scale_for

    try:
        full_scale_for(cal, scan.config)
    except ValueError as exc:
        raise ValueError(f"{args.calibration}: {exc}") from None
    res = identify_session(scan, cal, model, depth_model, capture_session=cap, index=args.frame, background=bg, cfg=cfg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    overlay_png(res, out / "material.png", title=f"{Path(args.capture or args.session).name}: {Path(model_path).name}")
    for i, o in enumerate(res.objects):
        f = (f"refused ({o.force.refused.split(': ', 1)[1]})" if o.force.refused else
             "none (opaque)" if o.force.force_n is None else f"{o.force.force_n:.1f} N")
        lift = f", test lift then {o.force.regrasp_force_n:.1f} N on slip" if o.force.test_lift else ""
        print(f"object {i} at {list(map(int, o.bbox))}: {o.material} (confidence {o.confidence:.2f}), force {f}{lift}"
              + (f" [{o.force.note}]" if o.force.note else ""))
    if not res.objects:
        print("no objects found on the table")
    t = res.timings_s
    print(f"compute: radar evidence {t['image']:.1f} s, depth {t['depth']:.2f} s, objects and classes {t['material']:.2f} s")
    print(f"wrote {out / 'material.png'}")
    if args.json:
        _made_parent(args.json).write_text(json.dumps({"objects": [o.to_dict() for o in res.objects],
                                                       "compute_s": res.timings_s}, indent=1))
        print(f"wrote {args.json}")
    return 0


class _Parser(argparse.ArgumentParser):
    """``argparse`` with one-line errors (the usage is one ``--help`` away); subparsers inherit it."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(plugins: bool = True) -> argparse.ArgumentParser:
    """The command line; ``plugins=False``: the host's own subcommands only (the plugged-in ones import
    the simulator, tens of MB a host command does not need)."""
    ap = _Parser(prog="fusegrasp", description="FuseGrasp edge: radar-camera fusion for "
                                 "grasping transparent objects")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = ap.add_subparsers(dest="command", required=True)

    c = sub.add_parser("config", help="show, check and convert configurations")
    c.add_argument("--config", type=input_file, help="project TOML configuration (default: built-in defaults)")
    c.add_argument("--write-cfg", type=output_file, metavar="OUT.cfg", help="write the TI CLI .cfg for the configuration")
    c.add_argument("--read-cfg", type=input_file, metavar="IN.cfg", help="read a TI CLI .cfg (checked against the limits)")
    c.add_argument("--dump", action="store_true", help="print the full TOML")
    c.add_argument("--summary", action="store_true", help="print derived quantities")
    c.set_defaults(func=_cmd_config)

    i = sub.add_parser("image", help="form the radar image of a scan session (PNG + .npy)")
    i.add_argument("session", type=input_file)
    i.add_argument("--out", type=output_dir, default="out/image", help="output folder")
    i.add_argument("--calibration", type=input_file, help="calibration JSON from `fusegrasp calibrate`")
    i.add_argument("--background", type=input_file, help="session of the empty workspace, same raster")
    i.add_argument("--pose", choices=("interp", "nearest"), default="interp", help="pose look-up per frame")
    i.add_argument("--latency-ms", type=finite_float, help="radar-arm offset to remove (default: the calibration's)")
    i.set_defaults(func=_cmd_image)

    k = sub.add_parser("calibrate", help="estimate channel calibration and radar-arm latency from a point-target scan")
    k.add_argument("session", type=input_file)
    k.add_argument("--out", type=output_file, default="calibration.json")
    k.add_argument("--target", type=finite_float, nargs=3, metavar=("X", "Y", "Z"), help="rough target position (m)")
    k.add_argument("--no-latency", action="store_true", help="do not estimate the radar-arm offset")
    k.add_argument("--background", type=input_file, help="session of the same raster without the target (removes the table)")
    fs = k.add_mutually_exclusive_group()
    fs.add_argument("--reflector-rcs", type=finite_float, metavar="M2",
                    help="the reflector's radar cross-section (m²): also measure the radar image's full scale, "
                         "which the depth networks' radar input needs")
    fs.add_argument("--reflector-edge", type=finite_float, metavar="M",
                    help="or a triangular trihedral's inner edge (m): its RCS 4πa⁴/(3λ²) at the band centre")
    k.set_defaults(func=_cmd_calibrate)

    dp = sub.add_parser("depth", help="complete the depth of a camera capture with the scan's radar (ONNX model)")
    dp.add_argument("session", type=input_file, help="scan session (radar frames and arm poses)")
    dp.add_argument("--capture", type=input_file, help="session holding the camera capture (default: the scan session)")
    dp.add_argument("--frame", type=int, default=-1, help="colour frame index in the capture (default: the last)")
    dp.add_argument("--calibration", type=input_file, help="calibration JSON with the radar full scale "
                    "(`fusegrasp calibrate --reflector-edge`; needed by radar models)")
    dp.add_argument("--background", type=input_file, help="session of the empty table, same raster (needed by radar models)")
    dp.add_argument("--model", type=input_file, default=None,
                    help="ONNX depth model (default: the shipped RGB-D + radar model, fusegrasp.models)")
    dp.add_argument("--manifest", type=input_file, help="its manifest (default: next to it, <name>.json)")
    dp.add_argument("--out", type=output_dir, default="out/depth", help="output folder")
    dp.set_defaults(func=_cmd_depth)

    mt = sub.add_parser("material", help="each object's material (glass, plastic, opaque), confidence and grip force")
    mt.add_argument("session", type=input_file, help="scan session (radar frames and arm poses)")
    mt.add_argument("--capture", type=input_file, help="session holding the camera capture (default: the scan session)")
    mt.add_argument("--frame", type=int, default=-1, help="colour frame index in the capture (default: the last)")
    mt.add_argument("--calibration", type=input_file, help="calibration JSON with the radar full scale (required)")
    mt.add_argument("--background", type=input_file, help="session of the empty table, same raster (required)")
    mt.add_argument("--config", type=input_file, help="TOML configuration whose [gripper] limits and [grip] policy "
                    "set the forces (default: the scan session's)")
    mt.add_argument("--model", type=input_file, help="ONNX material model (default: the shipped radar + RGB model)")
    mt.add_argument("--manifest", type=input_file, help="its manifest (default: next to it, <name>.json)")
    mt.add_argument("--out", type=output_dir, default="out/material", help="output folder (material.png)")
    mt.add_argument("--json", type=output_file, help="write the result as JSON (docs/design.md §6)")
    mt.set_defaults(func=_cmd_material)

    from .calib.cli import add_subcommands as add_calib
    from .emulate.cli import add_subcommand as add_emulate
    from .flash.cli import add_subcommands as add_flash
    from .grasp.cli import add_subcommand as add_grasp
    from .plugins import add_plugin_commands
    from .record.cli import add_subcommand as add_record
    from .run.cli import add_subcommand as add_run

    add_calib(sub)          # calibrate-hand-eye, calibrate-radar-mount, calibrate-gripper
    add_flash(sub)          # metaimage, flash
    add_record(sub)
    add_emulate(sub)
    add_grasp(sub)
    add_run(sub)            # the whole cycle
    if plugins:
        add_plugin_commands(sub)    # simulate, dataset, ... from the simulator package (fusegrasp.plugins)
    return ap


def _host_command(argv: list[str]) -> bool:
    """Whether ``argv`` names one of the host's own subcommands (then the plug-ins are not loaded)."""
    host = build_parser(plugins=False)
    names = next(a for a in host._actions if isinstance(a, argparse._SubParsersAction)).choices
    words = [a for a in argv if not a.startswith("-")]
    return bool(words) and words[0] in names


def _fail(exc: BaseException, code: int) -> int:
    print(f"error: {error_message(exc)}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(plugins=not _host_command(argv)).parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from .links.errors import LinkError

    try:
        return args.func(args)
    except LinkError as exc:                 # before OSError: a link timeout is also a TimeoutError
        return _fail(exc, EXIT_LINK)
    except (ValueError, struct.error, OSError) as exc:   # ValueError: ConfigError, SessionError, ModelError, ...
        return _fail(exc, EXIT_INPUT)


if __name__ == "__main__":
    raise SystemExit(main())
