"""The ``gaitfit`` command line (also ``python -m gaitfit``).

Error contract (DESIGN.md): bad input ends with a non-zero exit and exactly one line on
stderr beginning ``gaitfit: error:``; never a traceback, never a partly written file
(outputs are written atomically, see :mod:`gaitfit.io.atomic`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path

from .. import __version__, runtime
from ..errors import GaitfitError

__all__ = ["main", "build_parser"]

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors through the error contract."""

    def error(self, message):  # noqa: D401
        raise GaitfitError(f"{message} (see '{self.prog} --help')")


def _finite(text: str) -> float:
    """argparse type: a finite number (``nan`` and ``inf`` are refused)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = _finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def _fmt(examples: str) -> str:
    return "examples:\n" + "\n".join("  " + line for line in examples.strip().splitlines())


def _add_command(sub, name: str, help: str, examples: str) -> argparse.ArgumentParser:
    """One subcommand's parser: its help line, description and examples."""
    return sub.add_parser(
        name,
        help=help,
        description=help,
        epilog=_fmt(examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


# ---- one function per subcommand: its options (each with a help line) ----------------------
def _add_synth(sub) -> None:
    s = _add_command(
        sub,
        "synth",
        "synthesize a walker of a Table 4 pattern (writes FILE and <stem>.truth.json)",
        """
gaitfit synth --pattern 1.10-4.00 --out male.csv
gaitfit synth --pattern 0.98-0.25 --exaggerate 100 --cycles 4 --fps 60 --out f.npz
gaitfit synth --pattern 1.04-1.00 --torso-length 500 --units mm --out a.c3d
""",
    )
    s.add_argument("--pattern", required=True, help="Table 4 designation, e.g. 1.10-4.00")
    s.add_argument(
        "--exaggerate",
        type=_finite,
        default=0.0,
        metavar="PCT",
        help="exaggerate the torso rotations by PCT percent (default 0)",
    )
    s.add_argument(
        "--cycles", type=_finite, default=3.0, help="gait cycles to synthesize (default 3)"
    )
    s.add_argument("--fps", type=_finite, default=30.0, help="frame rate in Hz (default 30)")
    s.add_argument(
        "--torso-length",
        type=_finite,
        default=1.0,
        help="output units per torso (default 1: torso units)",
    )
    s.add_argument(
        "--units",
        default=None,
        help="unit name written with the data (default 'torso' for --torso-length 1, "
        "else 'unknown')",
    )
    s.add_argument("--out", required=True, help="FILE (.csv .npz .c3d .trc)")


def _add_render(sub) -> None:
    r = _add_command(
        sub,
        "render",
        "render a 3D trajectory as a point-light video",
        """
gaitfit render walker.csv --azimuth 45 --out walker.avi
gaitfit render walker.csv --azimuth 0 --elevation 10 --size 640x480 --noise 3 --out side.mp4
""",
    )
    r.add_argument("traj", help="3D trajectory file (.csv .npz .c3d .trc .bvh .amc .txt)")
    # the camera
    r.add_argument(
        "--azimuth",
        type=_finite,
        default=45.0,
        metavar="DEG",
        help="view azimuth: 0 side view from the walker's right, 45 right front (the "
        "thesis's observer, default), 90 front",
    )
    r.add_argument(
        "--elevation",
        type=_finite,
        default=0.0,
        metavar="DEG",
        help="view elevation, positive looking down from above (default 0)",
    )
    r.add_argument(
        "--projection",
        choices=["orthographic", "perspective"],
        default="orthographic",
        help="camera projection (default orthographic)",
    )
    r.add_argument(
        "--size", default="640x480", metavar="WxH", help="image size in pixels (default 640x480)"
    )
    r.add_argument(
        "--scale",
        type=_positive,
        default=None,
        metavar="PX",
        help="pixels per data unit (default: automatic: the walker's torso at 100 px, "
        "shrunk to fit the image)",
    )
    _add_map_option(r)
    # what is drawn
    r.add_argument(
        "--actor",
        choices=["points", "figure", "sack", "teapot", "broom"],
        default="points",
        help="what the motion drives: point lights (default), the skinned male figure, the "
        "flour sack, the Utah tea pot or the broom (the thesis's actor models)",
    )
    control = r.add_mutually_exclusive_group()
    control.add_argument(
        "--scramble",
        action="store_true",
        help="control display: each dot keeps its motion, started at a random place",
    )
    control.add_argument("--invert", action="store_true", help="control display: upside down")
    control.add_argument(
        "--mask-dots",
        type=int,
        default=None,
        metavar="N",
        help="control display: N extra dots moving like the walker's own, at random offsets",
    )
    r.add_argument(
        "--dot-sigma",
        type=_finite,
        default=2.0,
        metavar="PX",
        help="Gaussian dot radius (standard deviation) in pixels (default 2)",
    )
    r.add_argument(
        "--occlusion",
        choices=["none", "depth", "cutting"],
        default="none",
        help="dot occlusion: none, depth (behind the body), cutting (Cutting 1978b schedule)",
    )
    r.add_argument(
        "--mask",
        default=None,
        help="masking preset, e.g. ankles-only (see gaitfit.video.render.MASK_PRESETS)",
    )
    # the sensor
    r.add_argument(
        "--noise",
        type=_finite,
        default=0.0,
        metavar="SD",
        help="Gaussian sensor noise, standard deviation in 8-bit grey levels (default 0)",
    )
    r.add_argument("--seed", type=int, default=0, help="random seed of the noise (default 0)")
    r.add_argument("--out", required=True, metavar="VIDEO", help="output video (.avi .mp4 .mkv)")


def _add_track(sub) -> None:
    t = _add_command(
        sub,
        "track",
        "track the dots of a point-light video into labelled joints (image coordinates)",
        """
gaitfit track walker.avi --out tracks.csv
""",
    )
    t.add_argument("video", help="point-light video (.avi .mp4 .mkv)")
    _add_facing_option(t)
    t.add_argument(
        "--out",
        required=True,
        metavar="TRACKS.csv",
        help="tracked joints in image coordinates (.csv or .npz)",
    )


def _add_map_option(p) -> None:
    p.add_argument(
        "--map",
        default=None,
        metavar="FILE.json",
        help="marker mapping for .c3d/.trc input: a JSON object joint -> marker name or list "
        "of names to average (default: recognise CMU, Plug-in Gait and OpenSim sets)",
    )


def _add_facing_option(p) -> None:
    p.add_argument(
        "--facing",
        choices=["toward", "away"],
        default=None,
        help="which way the walker faces the camera, when occlusion cannot tell left from "
        "right (default: occlusion if significant, else toward)",
    )


def _add_stimuli(sub) -> None:
    s = _add_command(
        sub,
        "stimuli",
        "write the thesis's condition set as videos, truth JSONs and manifest.csv",
        """
gaitfit stimuli --out stimuli/
gaitfit stimuli --out small/ --levels 0,100 --size 320x240 --cycles 2 --azimuth 30
gaitfit stimuli --out all/ --controls scrambled,inverted,masked --mask-dots 13
""",
    )
    s.add_argument("--out", required=True, metavar="DIR", help="output folder (resumes a run)")
    s.add_argument(
        "--levels",
        default="0,50,100",
        metavar="PCTS",
        help="exaggeration levels in percent (default 0,50,100: average, exaggerated, "
        "highly exaggerated)",
    )
    s.add_argument(
        "--size", default="640x480", metavar="WxH", help="image size in pixels (default 640x480)"
    )
    s.add_argument(
        "--cycles", type=int, default=1, help="walk cycles per video, 36-frame loops (default 1)"
    )
    s.add_argument(
        "--azimuth", type=_finite, default=45.0, metavar="DEG", help="view azimuth (default 45)"
    )
    s.add_argument(
        "--elevation", type=_finite, default=0.0, metavar="DEG", help="view elevation (default 0)"
    )
    s.add_argument(
        "--controls",
        default="",
        metavar="LIST",
        help="also write the point-light conditions as control displays: any of "
        "scrambled,inverted,masked (default none)",
    )
    s.add_argument(
        "--mask-dots", type=int, default=13, metavar="N", help="extra dots of the masked control"
    )
    s.add_argument("--seed", type=int, default=0, help="random seed of the controls (default 0)")


def _add_view(p, what: str) -> None:
    """``--azimuth`` / ``--elevation`` of a known camera (2D inputs), ``--facing``."""
    p.add_argument(
        "--azimuth",
        type=_finite,
        default=None,
        metavar="DEG",
        help=f"{what}: the camera's known azimuth (0 side view from the walker's right, "
        "90 front); held fixed in the 2D fit (default: fitted)",
    )
    p.add_argument(
        "--elevation",
        type=_finite,
        default=None,
        metavar="DEG",
        help=f"{what}: the camera's known elevation (deg, positive looking down; default: fitted)",
    )
    p.add_argument(
        "--facing",
        choices=("toward", "away"),
        default=None,
        help="videos: the walker faces toward or away from the camera (tells the tracker "
        "left from right; default: from occlusions)",
    )


def _add_analyze(sub) -> None:
    a = _add_command(
        sub,
        "analyze",
        "fit the walker to videos or trajectory files and report the indices",
        """
gaitfit analyze data/synthetic/1.10-4.00.csv
gaitfit analyze walker.avi --json -
gaitfit analyze ../shared/data/external/cmu-mocap/02_01.c3d --json result.json
gaitfit analyze a.csv b.csv c.csv --jsonl results.jsonl
gaitfit analyze walker.mp4 --azimuth 45 --elevation 0
""",
    )
    a.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="video or trajectory file; several are fitted as one batch",
    )
    a.add_argument(
        "--json",
        default=None,
        metavar="FILE|-",
        help="write the result JSON (a list for several inputs); - prints it",
    )
    a.add_argument(
        "--jsonl",
        default=None,
        metavar="FILE|-",
        help="write one result JSON object per line; - prints them",
    )
    a.add_argument("--plot", default=None, metavar="OUT.png", help="save a plot (.png .svg .pdf)")
    a.add_argument(
        "--period",
        type=_positive,
        default=None,
        metavar="SECONDS",
        help="gait period in seconds (default: estimated from the ankles)",
    )
    a.add_argument("--joints", default=None, help="comma-separated subset of joints to fit")
    a.add_argument(
        "--asf",
        default=None,
        help="skeleton .asf for an .amc input (default: <subject>.asf beside it)",
    )
    _add_view(a, "videos and 2D inputs")
    _add_map_option(a)


def _add_roundtrip(sub) -> None:
    rt = _add_command(
        sub,
        "roundtrip",
        "synthesize -> (render -> track) -> fit, and compare with the truth",
        """
gaitfit roundtrip --pattern 1.10-4.00 --json -
gaitfit roundtrip --pattern 0.98-0.25 --azimuth 45 --noise 3 --json -
""",
    )
    rt.add_argument("--pattern", required=True, help="Table 4 designation, e.g. 1.10-4.00")
    rt.add_argument(
        "--exaggerate",
        type=_finite,
        default=0.0,
        metavar="PCT",
        help="exaggerate the torso rotations by PCT percent (default 0)",
    )
    rt.add_argument(
        "--azimuth",
        type=_finite,
        default=None,
        metavar="DEG",
        help="render a video at this azimuth and track it (default: fit 3D mm "
        "trajectories in a random orientation)",
    )
    rt.add_argument(
        "--noise",
        type=_finite,
        default=0.0,
        metavar="SD",
        help="noise SD: mm on 3D joints, or 8-bit grey levels with --azimuth (default 0)",
    )
    rt.add_argument(
        "--cycles", type=_finite, default=3.0, help="gait cycles to synthesize (default 3)"
    )
    rt.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    rt.add_argument(
        "--elevation",
        type=_finite,
        default=0.0,
        metavar="DEG",
        help="with --azimuth: the camera's elevation (default 0)",
    )
    rt.add_argument(
        "--known-view",
        action="store_true",
        help="with --azimuth: give the camera to the fit (as analyze --azimuth)",
    )
    rt.add_argument(
        "--json", default=None, metavar="FILE|-", help="write the comparison JSON; - prints it"
    )


def _add_report(sub) -> None:
    rp = _add_command(
        sub,
        "report",
        "one self-contained HTML page with plots and the table",
        """
gaitfit report data/synthetic/1.10-4.00.csv --out report.html
""",
    )
    rp.add_argument("input", help="video or trajectory file")
    rp.add_argument("--out", required=True, help="the HTML page to write")
    _add_view(rp, "a video or 2D input")
    _add_map_option(rp)


def _add_batch(sub) -> None:
    b = _add_command(
        sub,
        "batch",
        "fit many inputs on Dask; one JSON line per input, resumable",
        """
gaitfit batch data/synthetic/*.csv --out results.jsonl
gaitfit batch inputs.txt --out results.jsonl --resume
gaitfit batch clips/ --out results.jsonl --scheduler tcp://127.0.0.1:8786
""",
    )
    b.add_argument("inputs", nargs="+", help="files, globs, folders or list files (.lst, .txt)")
    b.add_argument(
        "--out", required=True, help="results file (.jsonl, or .parquet with pandas/pyarrow)"
    )
    b.add_argument(
        "--resume", action="store_true", help="skip the inputs already in --out and append"
    )
    b.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: a local cluster)",
    )
    b.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: one per core)"
    )
    _add_map_option(b)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with every subcommand (one ``_add_*`` function each)."""
    p = _Parser(
        prog="gaitfit",
        description="Fit the thesis's point-light walker (McLaughlin 1994, after Cutting "
        "1978) to tracked joints: center of moment, shoulder/hip rotations, torsion ratio.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_fmt(
            """
gaitfit analyze data/synthetic/1.10-4.00.csv
gaitfit synth --pattern 0.98-0.25 --cycles 3 --out walker.csv
gaitfit render walker.csv --azimuth 45 --out walker.avi
gaitfit track walker.avi --out tracks.csv
gaitfit roundtrip --pattern 1.10-4.00 --azimuth 45 --json -
"""
        ),
    )
    p.add_argument("--version", action="version", version=f"gaitfit {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for add_options, _run in _SUBCOMMANDS.values():
        add_options(sub)
    return p


# ---- commands ----------------------------------------------------------------------------
def _cmd_synth(args) -> int:
    from .. import io
    from ..io.atomic import atomic_path
    from ..model.patterns import exaggerate, pattern
    from ..model.walker import synthesize

    out = Path(args.out)
    if out.suffix.lower() not in io.WRITERS:
        raise GaitfitError(
            f"{out}: cannot write {out.suffix or '(no suffix)'}; use one of "
            f"{', '.join(sorted(io.WRITERS))}"
        )
    if not (args.torso_length > 0):
        raise GaitfitError(f"--torso-length must be > 0, got {args.torso_length}")
    params = pattern(args.pattern, torso_length=args.torso_length)
    if args.exaggerate:
        params = exaggerate(params, args.exaggerate)
    units = args.units or ("torso" if args.torso_length == 1.0 else "unknown")
    traj = synthesize(params, fps=args.fps, cycles=args.cycles, units=units)
    truth = truth_dict(params, pattern_name=args.pattern, exaggerate=args.exaggerate)
    truth.update(fps=args.fps, cycles=args.cycles, frames=traj.n_frames, units=units)
    truth_path = out.with_name(out.stem + ".truth.json")
    with atomic_path(truth_path) as tmp_truth:
        tmp_truth.write_text(json.dumps(truth, indent=2) + "\n")
        io.write_trajectory(out, traj)
    print(f"wrote {out} ({traj.n_frames} frames) and {truth_path}")
    return 0


def truth_dict(params, *, pattern_name=None, exaggerate=0.0) -> dict:
    """Ground truth of a synthesized walker: every parameter and index."""
    d = params.to_dict()
    sr, hr = d["shoulder_rotation_deg"], d["hip_rotation_deg"]
    d["indices"] = {
        "cm": d["cm"],
        "torsion_ratio": d["torsion_ratio"],
        "shoulder_hip_ratio": d["shoulder_hip_ratio"],
        "period_s": d["period_s"],
        "shoulder_rotation_deg": dict(zip("xyz", sr, strict=True)),
        "hip_rotation_deg": dict(zip("xyz", hr, strict=True)),
    }
    d["pattern"] = pattern_name
    d["exaggerate_percent"] = exaggerate
    d["conventions"] = (
        "body world frame: x forward, y up, z right; lengths in torso units x torso_length; "
        "angles in degrees; see gaitfit.model"
    )
    return d


def _cmd_render(args) -> int:
    from ..model.camera import Camera
    from ..video.render import render_video

    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise GaitfitError(f"--size must look like 640x480, got {args.size!r}") from None
    traj = read_input_trajectory(args.traj, mapping=args.map)
    if traj.dim != 3:
        raise GaitfitError(f"{args.traj}: render needs a 3D trajectory, this one is 2D")
    control = (
        "scrambled"
        if args.scramble
        else "inverted"
        if args.invert
        else "masked"
        if args.mask_dots is not None
        else None
    )
    if args.actor != "points" or control is not None:
        from .stimuli import render_actor_file

        if args.mask_dots is not None and args.mask_dots < 1:
            raise GaitfitError(f"--mask-dots must be at least 1, got {args.mask_dots}")
        render_actor_file(
            traj,
            args.out,
            actor=args.actor,
            azimuth=args.azimuth,
            elevation=args.elevation,
            size=args.size,
            projection=args.projection,
            control=control,
            mask_dots=args.mask_dots or 13,
            seed=args.seed,
        )
        print(f"wrote {args.out}")
        return 0
    cam = Camera(
        azimuth_deg=args.azimuth,
        elevation_deg=args.elevation,
        image_size=(w, h),
        projection=args.projection,
    )
    render_video(
        traj,
        cam,
        args.out,
        noise_sd=args.noise,
        dot_sigma=args.dot_sigma,
        occlusion=args.occlusion,
        mask=args.mask,
        seed=args.seed,
        scale=args.scale,
    )
    print(f"wrote {args.out}")
    return 0


def _cmd_track(args) -> int:
    from .. import io
    from ..video.track import track_video

    out = Path(args.out)
    if out.suffix.lower() not in io.WRITERS:
        raise GaitfitError(f"{out}: tracks are written as .csv or .npz")
    traj = track_video(args.video, facing=args.facing)
    io.write_trajectory(out, traj)
    print(f"wrote {out} ({traj.n_frames} frames)")
    return 0


def _cmd_stimuli(args) -> int:
    from .stimuli import write_stimuli

    controls = [c.strip() for c in args.controls.split(",") if c.strip()]
    rows = write_stimuli(
        args.out,
        levels=args.levels,
        size=args.size,
        cycles=args.cycles,
        azimuth=args.azimuth,
        elevation=args.elevation,
        controls=controls,
        mask_dots=args.mask_dots,
        seed=args.seed,
    )
    print(f"wrote {len(rows)} conditions to {args.out} (manifest.csv)")
    return 0


def read_input_trajectory(path, *, mapping=None):
    """Read a trajectory file for a command; ``mapping`` (``--map``) applies to markers."""
    from .. import io

    if mapping is None:
        return io.read_trajectory(path)
    if Path(path).suffix.lower() not in (".c3d", ".trc"):
        raise GaitfitError(f"{path}: --map applies to marker files (.c3d, .trc)")
    return io.read_trajectory(path, mapping=str(mapping))


def _write_json_outputs(results: list[dict], json_dest, jsonl_dest) -> None:
    from ..io.atomic import atomic_path

    if json_dest is not None:
        payload = json.dumps(results[0] if len(results) == 1 else results, indent=2)
        if json_dest == "-":
            print(payload)
        else:
            with atomic_path(json_dest) as tmp:
                tmp.write_text(payload + "\n")
    if jsonl_dest is not None:
        lines = "".join(json.dumps(r) + "\n" for r in results)
        if jsonl_dest == "-":
            sys.stdout.write(lines)
        else:
            with atomic_path(jsonl_dest) as tmp:
                tmp.write_text(lines)


def _cmd_analyze(args) -> int:
    from .analyze import analyze_inputs, format_table

    joints = tuple(j.strip() for j in args.joints.split(",")) if args.joints else None
    if args.plot and Path(args.plot).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise GaitfitError(f"--plot {args.plot}: use a .png, .svg or .pdf file name")
    results = analyze_inputs(
        args.inputs,
        period_s=args.period,
        joints=joints,
        asf=args.asf,
        azimuth_deg=args.azimuth,
        elevation_deg=args.elevation,
        facing=args.facing,
        mapping=args.map,
    )
    if len(results) == 1 and results[0].get("error"):
        raise GaitfitError(results[0]["error"])  # nothing is written for a failed input
    _write_json_outputs(results, args.json, args.jsonl)
    if args.json != "-" and args.jsonl != "-":
        print(format_table(results))
    if args.plot:
        from ..plot import save_result_plot

        save_result_plot(results, args.plot)
    failed = [r for r in results if r.get("error")]
    if failed:
        if len(results) == 1:
            raise GaitfitError(failed[0]["error"])
        print(
            f"gaitfit: error: {len(failed)} of {len(results)} inputs failed "
            f"(see their 'error' fields)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    return 0


def _cmd_roundtrip(args) -> int:
    from .analyze import roundtrip

    res = roundtrip(
        args.pattern,
        exaggerate=args.exaggerate,
        azimuth=args.azimuth,
        noise=args.noise,
        cycles=args.cycles,
        seed=args.seed,
        elevation=args.elevation,
        known_view=args.known_view,
    )
    if args.json is not None:
        _write_json_outputs([res], args.json, None)
    if args.json != "-":
        from .analyze import format_roundtrip

        print(format_roundtrip(res))
    return 0


def _cmd_report(args) -> int:
    from .report import write_report

    write_report(
        args.input,
        args.out,
        azimuth_deg=args.azimuth,
        elevation_deg=args.elevation,
        facing=args.facing,
        mapping=args.map,
    )
    print(f"wrote {args.out}")
    return 0


def _cmd_batch(args) -> int:
    from .batch import run_batch

    return run_batch(
        args.inputs,
        out=args.out,
        resume=args.resume,
        scheduler=args.scheduler,
        workers=args.workers,
        mapping=args.map,
    )


#: name -> (adds its options to the parser, runs it); the order of ``gaitfit --help``.
#: A new subcommand is one ``_add_<name>`` function, one ``_cmd_<name>`` and one row here.
_SUBCOMMANDS = {
    "synth": (_add_synth, _cmd_synth),
    "render": (_add_render, _cmd_render),
    "track": (_add_track, _cmd_track),
    "analyze": (_add_analyze, _cmd_analyze),
    "roundtrip": (_add_roundtrip, _cmd_roundtrip),
    "report": (_add_report, _cmd_report),
    "batch": (_add_batch, _cmd_batch),
    "stimuli": (_add_stimuli, _cmd_stimuli),
}


def main(argv=None) -> int:
    """Entry point: returns the exit status (0 ok, 2 bad input, 3 internal error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_BAD_INPUT
        one = (args.command == "analyze" and len(args.inputs) == 1) or args.command == "roundtrip"
        runtime.configure(fast=one)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=DeprecationWarning)
            return int(_SUBCOMMANDS[args.command][1](args) or 0)
    except GaitfitError as e:
        msg = " ".join(str(e).split())
        print(f"gaitfit: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("gaitfit: error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except MemoryError:
        print("gaitfit: error: out of memory; analyse a shorter recording", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as e:  # never a traceback (DESIGN.md); say it is our bug
        msg = " ".join(f"{type(e).__name__}: {e}".split())[:500]
        print(f"gaitfit: error: internal error ({msg}); please report it", file=sys.stderr)
        if os.environ.get("GAITFIT_DEBUG"):
            raise
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
