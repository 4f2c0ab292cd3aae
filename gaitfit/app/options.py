"""The ``gaitfit`` command line's options: one function per subcommand, a help line each.

:func:`build_parser` builds the whole parser; :mod:`gaitfit.app.cli` runs the commands.
Usage errors raise :class:`~gaitfit.errors.GaitfitError` (the error contract).
"""

from __future__ import annotations

import argparse
import math

from .. import __version__
from ..errors import GaitfitError

__all__ = ["build_parser", "OPTIONS"]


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
    _add_asf_option(r)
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


def _add_asf_option(p) -> None:
    p.add_argument(
        "--asf",
        default=None,
        metavar="SKELETON.asf",
        help="skeleton .asf for an .amc input (default: <subject>.asf beside it)",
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
    _add_asf_option(a)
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
    _add_asf_option(rp)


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


#: subcommand -> the function that adds its parser and options
OPTIONS = {
    "synth": _add_synth,
    "render": _add_render,
    "track": _add_track,
    "analyze": _add_analyze,
    "roundtrip": _add_roundtrip,
    "report": _add_report,
    "batch": _add_batch,
    "stimuli": _add_stimuli,
}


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
    for add_options in OPTIONS.values():
        add_options(sub)
    return p
