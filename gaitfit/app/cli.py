"""The ``gaitfit`` command line (also ``python -m gaitfit``).

Error contract (DESIGN.md): bad input ends with a non-zero exit and exactly one line on
stderr beginning ``gaitfit: error:``; never a traceback, never a partly written file
(outputs are written atomically, see :mod:`gaitfit.io.atomic`).
"""

from __future__ import annotations

import functools
import json
import os
import sys
import warnings
from pathlib import Path

from .. import runtime
from ..errors import GaitfitError, GaitfitWarning
from .options import build_parser

__all__ = ["main", "build_parser"]

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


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


def _warn_sideways(traj) -> None:
    """A :class:`GaitfitWarning` when the recording's legs swing along its shoulder and
    hip lines (:func:`gaitfit.core.bodyframe.sideways_share`): its point-light figure
    will step sideways, and the labeller's walking templates will not fit it."""
    from ..core.bodyframe import SIDEWAYS_SHARE, sideways_share
    from ..fitting.diagnostics import Sideways
    from ..results import warning_text

    share = sideways_share(traj.canonical())
    if share > SIDEWAYS_SHARE:
        warnings.warn(warning_text(Sideways(share)), GaitfitWarning, stacklevel=2)


def _cmd_render(args) -> int:
    from ..model.camera import Camera
    from ..video.render import render_video

    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise GaitfitError(f"--size must look like 640x480, got {args.size!r}") from None
    traj = read_input_trajectory(args.traj, mapping=args.map, asf=getattr(args, "asf", None))
    if traj.dim != 3:
        raise GaitfitError(f"{args.traj}: render needs a 3D trajectory, this one is 2D")
    _warn_sideways(traj)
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


def read_input_trajectory(path, *, mapping=None, asf=None):
    """Read a trajectory file for a command; ``mapping`` (``--map``) applies to markers,
    ``asf`` (``--asf``) to an .amc file's skeleton."""
    from .. import io

    if asf is not None and Path(path).suffix.lower() == ".amc":
        return io.read_trajectory(path, asf=asf)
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
        asf=args.asf,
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


#: subcommand -> the function that runs it.  A new subcommand is one ``_add_<name>``
#: function and a row of ``options.OPTIONS`` (its parser, the order of ``gaitfit --help``),
#: one ``_cmd_<name>`` and a row here.
_COMMANDS = {
    "synth": _cmd_synth,
    "render": _cmd_render,
    "track": _cmd_track,
    "analyze": _cmd_analyze,
    "roundtrip": _cmd_roundtrip,
    "report": _cmd_report,
    "batch": _cmd_batch,
    "stimuli": _cmd_stimuli,
}


def _keep_warning(said: list[str], message, category, filename, lineno, file=None, line=None):
    """``warnings.showwarning`` of a command: a :class:`GaitfitWarning` (a reader's note,
    such as a left-out reference pose) is kept for :func:`_print_warnings`; any other
    warning (numpy's RuntimeWarning on an all-NaN slice ...) is not for the terminal
    (``GAITFIT_DEBUG=1`` shows it)."""
    if issubclass(category, GaitfitWarning):
        text = " ".join(str(message).split())
        if text not in said:
            said.append(text)
    elif os.environ.get("GAITFIT_DEBUG"):
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _print_warnings(said: list[str], args, rc: int) -> None:
    """A successful command's kept warnings, one ``warning:`` line each on stdout (as the
    analyze table prints a fit's), unless stdout carries JSON (``--json -``); a failed
    command says only its one error line."""
    if rc != 0 or not said or "-" in (getattr(args, "json", None), getattr(args, "jsonl", None)):
        return
    for text in said:
        print(f"warning: {text}")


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
        said: list[str] = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=DeprecationWarning)
            warnings.showwarning = functools.partial(_keep_warning, said)
            rc = int(_COMMANDS[args.command](args) or 0)
        _print_warnings(said, args, rc)
        return rc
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
