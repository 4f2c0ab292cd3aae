"""Point-light video tracking: detect dots, link them over frames, label the joints.

Image coordinates throughout: ``[x, y]`` with x to the right and y *down*, in pixels,
the centre of the top-left pixel at (0, 0) (DESIGN.md).

The pipeline chains one module per stage, streaming (each frame is processed as it is
decoded; only the per-frame detections, a few numbers per dot, are kept):

1. :mod:`gaitfit.video.frames`: decoding (and the progress bar).
2. :func:`gaitfit.video.detect.detect`: sub-pixel dot centres (Cramer-Rao efficient).
3. :class:`gaitfit.video.link.Linker`: tracklets, frame to frame.
4. :func:`gaitfit.video.label.label`: view, rhythm and joint labels from the templates
   of the thesis's walker and of real walks; :func:`gaitfit.video.label.label_detections`: per-detection
   labels, strays included.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError
from .detect import detect
from .frames import progress as progress_bar
from .frames import read_frames, video_info
from .label import label, label_detections, label_tracks
from .link import Linker, link

__all__ = [
    "TrackResult",
    "detect",
    "link",
    "label_tracks",
    "track_frames",
    "track_video",
    "track_video_result",
    "read_frames",
]


class TrackResult(NamedTuple):
    """Output of :func:`track_frames`.

    Attributes:
        trajectory: labelled 2D image trajectory (13 canonical joints, px, y down, NaN =
            not seen or not labelled).
        confidence: ``{joint: 0..1}`` confidence of each label (share of the joint's
            frames whose dot the template fit also assigned to it, times the left/right
            confidence); 0 for a joint never labelled.
        azimuth_deg: fitted viewing azimuth (0 = right side, 90 = front).
        period_frames: fitted gait period in frames.
        n_tracklets: tracklets produced by linking (before labelling).
        n_tracks: labelled joints with at least one position (13 for a full walker).
        detections: per-frame ``(n, 2)`` detections (px).
        tracklet_ids: per-frame tracklet id of each detection.
        labels: ``{tracklet id: joint index}`` of the labelled tracklets.
        lr_confidence: confidence (0.5 = coin toss .. 1) that left and right are not
            swapped (:class:`gaitfit.video.label.LeftRight`).
        lr_method: what decided left/right: ``"occlusion"``, ``"facing prior"``,
            ``"facing given"`` or ``"undetermined"``.
        lr_p_value: p of the occlusion asymmetry test (two-sided; NaN: not run).
        heading: what chose the front or the back quarter (``az`` or ``180 - az``):
            ``"rhythm"`` or ``"ankle loop"`` (:mod:`gaitfit.video.heading`).
        heading_p: p of the ankle-loop test (two-sided; 1: too few cycles).
    """

    trajectory: Trajectory
    confidence: dict
    azimuth_deg: float
    period_frames: float
    n_tracklets: int
    n_tracks: int
    detections: list
    tracklet_ids: list
    labels: dict
    lr_confidence: float = float("nan")
    lr_method: str = ""
    lr_p_value: float = float("nan")
    heading: str = ""
    heading_p: float = float("nan")


def track_frames(
    frames: Iterable,
    fps: float,
    *,
    progress=None,
    sigma=None,
    facing: str | None = None,
    templates=None,
) -> TrackResult:
    """Track an iterable of frames (2D arrays) at ``fps`` Hz; frames are consumed one by
    one and not kept.  Returns a :class:`TrackResult` (image coordinates, px, y down).

    ``sigma``: dot sd in px (default: measured on the first frame with 3 or more dots).
    ``facing``: ``"toward"``/``"away"`` the camera, or ``None`` (occlusion if
    significant, else toward; :func:`gaitfit.video.label.decide_left_right`).
    ``templates``: the walkers the labeller tries (:func:`gaitfit.video.label.label`;
    default the thesis's and the mean real walk).
    ``progress`` is accepted for symmetry with :func:`track_video_result` (which draws
    the bar); frames passed here are not wrapped.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps must be a positive number, got {fps}")
    lk = Linker()
    dets, ids, alts = [], [], []
    sig = sigma
    for t, fr in enumerate(frames):
        if sig is None:  # measure the dot size on the first frame with dots, then fix it
            d, info = detect(fr, return_info=True)
            if len(d) >= 3:
                sig = info["sigma"]
        else:
            d = detect(fr, sigma=sig)
        dets.append(d)
        ids.append(lk.step(t, d))
        alts.append(lk.alt)
    n = len(dets)
    if n == 0:
        raise GaitfitError("the video has no frames; check the file")
    counts = np.array([len(d) for d in dets])
    if counts.max() == 0:
        raise GaitfitError(
            "no dots found in any frame; is this a point-light video (white dots on black)?"
        )
    if np.median(counts) < 5:
        raise GaitfitError(
            f"only {int(np.median(counts))} dots per frame (median); a point-light walker "
            "needs at least 5 visible joints to be labelled"
        )
    if facing not in (None, "toward", "away"):
        raise GaitfitError(f"facing must be 'toward' or 'away', got {facing!r}")
    lab = label(dets, ids, fps=float(fps), facing=facing, templates=templates)
    per_det = label_detections(dets, ids, alts, lab)
    pos = np.full((n, 13, 2), np.nan)
    for t in range(n):
        ok = per_det[t] >= 0
        pos[t, per_det[t][ok]] = dets[t][ok]
    traj = Trajectory.from_array(pos, fps=float(fps), units="px", coords="image")
    nt = int(np.any(np.isfinite(pos[..., 0]), axis=0).sum())
    return TrackResult(
        trajectory=traj,
        confidence={j: float(lab.confidence[i]) for i, j in enumerate(JOINTS)},
        azimuth_deg=float(lab.azimuth),
        period_frames=float(1.0 / lab.f),
        n_tracklets=int(max((i.max() for i in ids if len(i)), default=-1)) + 1,
        n_tracks=nt,
        detections=dets,
        tracklet_ids=ids,
        labels=lab.labels,
        lr_confidence=float(lab.left_right.confidence),
        lr_method=lab.left_right.method,
        lr_p_value=float(lab.left_right.p_value),
        heading=lab.heading,
        heading_p=float(lab.heading_p),
    )


def track_video_result(path, *, progress=None, sigma=None, facing=None) -> TrackResult:
    """Track a video file; returns the full :class:`TrackResult`.  ``progress``: a bar on
    stderr (default: when stderr is a terminal); ``facing`` as in :func:`track_frames`."""
    frames = read_frames(path)
    first = next(frames)  # raises GaitfitError for bad files
    fps, n = video_info(path)

    def chain():
        yield first
        yield from frames

    return track_frames(progress_bar(chain(), n or None, progress), fps, sigma=sigma, facing=facing)


def track_video(path, *, progress=None, facing=None) -> Trajectory:
    """Track a point-light video: labelled 2D joints (px, x right, y down), fps of the
    video, NaN where a joint was not seen or could not be labelled."""
    return track_video_result(path, progress=progress, facing=facing).trajectory
