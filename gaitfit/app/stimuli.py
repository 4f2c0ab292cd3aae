"""``gaitfit stimuli``: the thesis's condition set as videos, truth JSONs and a manifest.

Each condition (:func:`gaitfit.stimuli.conditions.condition_set`) becomes
``DIR/<actor>-<condition>-<level>[-<control>].mkv`` (FFV1, lossless grayscale) and its
``.truth.json``; ``DIR/manifest.csv`` lists them all with the columns
``actor, condition, level, torsion_ratio, cm, shoulder_hip_ratio, file``.

Every video is a loop "generated as a series of 36 frames with frame 1 and frame 36
matching so that in play-back the sequence may be cycled indefinitely using frames 1
through 35" (Overview): ``35 * cycles + 1`` frames at 30 fps, the camera following the
walker at its exact speed.  Each output is written atomically; a video whose truth JSON
exists is complete and is skipped, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..core.params import FRAMES_PER_CYCLE
from ..errors import GaitfitError
from ..io.atomic import atomic_path

__all__ = ["MANIFEST_COLUMNS", "write_stimuli", "render_actor_file", "parse_size", "parse_levels"]

MANIFEST_COLUMNS = ("actor", "condition", "level", "torsion_ratio", "cm", "shoulder_hip_ratio",
                    "file")  # fmt: skip
FPS = 30.0


def parse_size(size) -> tuple[int, int]:
    """``"640x480"`` or ``(640, 480)`` -> ``(640, 480)``; at least 8 x 8."""
    if isinstance(size, str):
        parts = size.lower().replace("×", "x").split("x")
        try:
            wh = tuple(int(p) for p in parts)
        except ValueError:
            wh = ()
    else:
        try:
            wh = tuple(int(v) for v in size)
        except (TypeError, ValueError):
            wh = ()
    if len(wh) != 2 or min(wh) < 8:
        raise GaitfitError(
            f"size must be WIDTHxHEIGHT with both at least 8, e.g. 640x480; got {size!r}"
        )
    return wh


def parse_levels(levels) -> tuple[float, ...]:
    """``"0,50,100"`` or a sequence -> floats (validated by the condition set)."""
    if isinstance(levels, str):
        try:
            return tuple(float(v) for v in levels.split(",") if v.strip())
        except ValueError:
            raise GaitfitError(
                f"levels must be comma-separated percents, e.g. 0,50,100; got {levels!r}"
            ) from None
    return tuple(levels)


def _truth(cond, params, frames, rtruth) -> dict:
    return {
        "actor": cond.actor,
        "actor_model": rtruth["actor_model"],
        "condition": cond.condition,
        "level_percent": cond.level,
        "control": cond.control,
        "torsion_ratio": float(params.torsion_ratio),
        "cm": float(params.cm),
        "shoulder_hip_ratio": float(params.shoulder_hip_ratio),
        "params": params.to_dict(),
        "frames": int(frames.shape[0]),
        "fps": FPS,
        "loop": "the last frame equals the first; play frames 1..N-1 cyclically",
        "render": {k: v for k, v in rtruth.items() if k != "targets"},
    }


def _row(cond, params, file) -> dict:
    return {"actor": cond.actor, "condition": cond.label, "level": f"{cond.level:g}",
            "torsion_ratio": f"{float(params.torsion_ratio):.6g}", "cm": f"{float(params.cm):.6g}",
            "shoulder_hip_ratio": f"{float(params.shoulder_hip_ratio):.6g}", "file": file}  # fmt: skip


def write_stimuli(
    out_dir,
    *,
    levels=(0.0, 50.0, 100.0),
    size=(640, 480),
    cycles: int = 1,
    azimuth: float = 45.0,
    elevation: float = 0.0,
    controls=(),
    mask_dots: int = 13,
    seed: int = 0,
    actors=None,
    progress=None,
) -> list[dict]:
    """Write the condition set to ``out_dir``; returns the manifest rows.

    Args:
        out_dir: output folder (created).
        levels: exaggeration levels in percent (``"0,50,100"`` or numbers > -100).
        size: ``(width, height)`` or ``"WxH"``.
        cycles: whole walk cycles per video (``35 * cycles + 1`` frames).
        azimuth, elevation: the view (degrees; 45 = the thesis's right-front observer).
        controls: any of ``scrambled``, ``inverted``, ``masked``: the point-light
            conditions again with that control (condition ``<name>+<control>``).
        mask_dots, seed: the masked control's extra dots; the random seed of the controls.
        actors: restrict to these actors (default all five).
        progress: optional callable ``progress(done, total, name, skipped)``.
    """
    from ..stimuli.actors import ACTORS, render_actor
    from ..stimuli.conditions import condition_params, condition_set
    from ..stimuli.video import write_video

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise GaitfitError(f"--out {out} is a file; give a folder for the stimuli")
    wh = parse_size(size)
    if isinstance(cycles, bool) or not float(cycles) == int(cycles) or int(cycles) < 1:
        raise GaitfitError(f"cycles must be a whole number >= 1, got {cycles!r}")
    cycles = int(cycles)
    for name, v in (("azimuth", azimuth), ("elevation", elevation)):
        if not math.isfinite(float(v)):
            raise GaitfitError(f"{name} must be a finite number of degrees, got {v!r}")
    conds = condition_set(parse_levels(levels), controls=controls)
    if actors is not None:
        want = {str(a).strip().lower() for a in actors}
        bad = want - set(ACTORS)
        if bad:
            raise GaitfitError(f"unknown actor(s) {sorted(bad)}; use {', '.join(ACTORS)}")
        conds = [c for c in conds if c.actor in want]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise GaitfitError(f"cannot create the output folder {out}: {e.strerror}") from None
    n_frames = FRAMES_PER_CYCLE * cycles + 1
    rows = []
    for i, cond in enumerate(conds):
        params = condition_params(cond.condition, cond.level)
        video = out / f"{cond.name}.mkv"
        truth_path = out / f"{cond.name}.truth.json"
        skipped = video.exists() and truth_path.exists()
        if not skipped:
            times = np.arange(n_frames) * float(params.period_s) / FRAMES_PER_CYCLE
            frames, rtruth = render_actor(
                params, actor=cond.actor, size=wh, azimuth=azimuth, elevation=elevation,
                times=times, fps=FPS, control=cond.control, mask_dots=mask_dots,
                seed=seed + i, return_truth=True,
            )  # fmt: skip
            write_video(frames, video, fps=FPS)
            with atomic_path(truth_path) as tmp:
                tmp.write_text(json.dumps(_truth(cond, params, frames, rtruth), indent=1))
        rows.append(_row(cond, params, video.name))
        if progress is not None:
            progress(i + 1, len(conds), cond.name, skipped)
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=MANIFEST_COLUMNS, lineterminator="\n")
    wr.writeheader()
    wr.writerows(rows)
    with atomic_path(out / "manifest.csv") as tmp:
        tmp.write_text(buf.getvalue())
    return rows


def _fill_gaps(pos: np.ndarray) -> tuple[np.ndarray, int]:
    """Linear interpolation over time of missing samples (ends held); count filled."""
    out = pos.copy()
    t = np.arange(pos.shape[0])
    filled = 0
    for j in range(pos.shape[1]):
        for k in range(pos.shape[2]):
            y = pos[:, j, k]
            ok = np.isfinite(y)
            if ok.all():
                continue
            if ok.sum() < 2:
                raise GaitfitError(
                    f"joint {j} is missing in almost every frame; an actor needs all 13 joints"
                )
            out[:, j, k] = np.interp(t, t[ok], y[ok])
            filled += int((~ok).sum())
    return out, filled


def render_actor_file(
    traj,
    out,
    *,
    actor: str = "figure",
    azimuth: float = 45.0,
    elevation: float = 0.0,
    size="640x480",
    projection: str = "orthographic",
    control: str | None = None,
    mask_dots: int = 13,
    seed: int = 0,
) -> dict:
    """``gaitfit render TRAJ --actor ... [--scramble | --invert | --mask-dots N]``: render a
    3D trajectory file (any reader, any orientation and units) with an actor model to the
    video ``out`` and its ``<stem>.truth.json``; returns the truth dict.  Gaps (missing
    samples) are filled by linear interpolation over time and counted in the truth."""
    from .. import io
    from ..core.trajectory import Trajectory
    from ..model.camera import Camera
    from ..stimuli.actors import render_actor
    from ..stimuli.video import CODECS, write_video

    out = Path(out)
    if out.suffix.lower() not in CODECS:
        raise GaitfitError(f"{out}: write the video as .mkv, .avi or .mp4")
    wh = parse_size(size)
    tr = traj if isinstance(traj, Trajectory) else io.read_trajectory(traj)
    if tr.dim != 3:
        raise GaitfitError(f"{traj}: an actor needs a 3D trajectory, this one is 2D")
    pos, filled = _fill_gaps(np.asarray(tr.canonical().positions, float))
    cam = Camera(azimuth_deg=float(azimuth), elevation_deg=float(elevation), image_size=wh,
                 projection=projection)  # fmt: skip
    frames, rtruth = render_actor(pos, cam, actor=actor, fps=float(tr.fps), control=control,
                                  mask_dots=mask_dots, seed=seed, return_truth=True)  # fmt: skip
    truth = {"input": str(traj) if not isinstance(traj, Trajectory) else None,
             "frames": int(frames.shape[0]), "fps": float(tr.fps), "filled_samples": filled,
             **rtruth}  # fmt: skip
    write_video(frames, out, fps=float(tr.fps))
    with atomic_path(out.with_name(out.stem + ".truth.json")) as tmp:
        tmp.write_text(json.dumps(truth, indent=1))
    return truth
