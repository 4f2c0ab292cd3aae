"""Point-light video renderer: white Gaussian dots on black, with known truth.

Conventions (DESIGN.md): image x to the right, y *down*, pixels, centre of the top-left
pixel at (0, 0); the camera is :class:`gaitfit.model.camera.Camera` (azimuth 0 = side view from
the walker's right, 45 = right front, 90 = front), azimuth measured from the walker's
heading.

Units and orientation (:func:`placement`): any 3D trajectory is accepted -- motion
capture in millimetres with z up, BVH in metres with y up, a Kinect recording walking
toward the sensor, a synthesized walker in torso units.  Up is the ankles -> head
direction, forward the mean hip velocity (on a treadmill, the ankles' swing axis), both
snapped to a coordinate axis when within a few degrees, so data already in the body
world frame (x forward, y up, z to the walker's right) are used exactly as they are; a
left-handed recording is mirrored so that ``r_`` joints stay on the walker's right.
Scale: ``scale=`` pixels per data unit when given; data in ``"torso"`` units are drawn
at the camera's ``scale`` pixels per unit (default 100); any other units are measured in
torsos (median shoulder-midpoint to hip-midpoint distance) and drawn at ``scale`` pixels
per torso, shrunk if the followed figure would fill more than 90 % of the image.  A
trajectory none of whose dots would land in the image raises ``GaitfitError`` instead of
writing a blank video.

A dot is the pixel-integrated (anti-aliased) isotropic Gaussian of standard deviation
``dot_sigma`` pixels centred at the projected joint, with peak value ``amplitude`` above
``background`` (8-bit levels); overlapping dots add; Gaussian sensor noise of standard
deviation ``noise_sd`` is added before rounding and clipping to ``uint8``.

Visibility of a joint in a frame is the product of: the occlusion option (``"none"``;
``"depth"``: hidden behind a capsule model of the body; ``"cutting"``: the Cutting (1978b)
schedule), the ``mask`` preset, random drops (``drop``), and the dot lying in the image.
:func:`render_truth` returns exactly the positions and visibility used for the frames.

Departure from Cutting: his walker never drew the left shoulder and the left hip; with
``occlusion="cutting"`` they are drawn in every frame here (so that all 13 joints can be
tracked and scored), and only the scheduled joints (left ankle, knee, wrist, elbow, right
hip) come and go.  Combine with ``mask`` to hide them as Cutting did.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.special import erf

from ..core.bodyframe import side_basis
from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError
from ..io.atomic import atomic_path
from ..model.camera import Camera, depth, project
from ..model.cutting import cutting_visibility
from .frames import resolve_codec, write_video

__all__ = [
    "MASK_PRESETS",
    "Placement",
    "RenderTruth",
    "cutting_schedule",
    "gait_phase",
    "placement",
    "render_frames",
    "render_truth",
    "render_video",
]

#: Masking presets: joints *shown* (after Kozlowski & Cutting 1977, 1978).
MASK_PRESETS: dict[str, tuple[str, ...]] = {
    "none": JOINTS,
    "ankles-only": ("r_ankle", "l_ankle"),
    "no-hips-shoulders": tuple(
        j for j in JOINTS if j not in ("r_hip", "l_hip", "r_shoulder", "l_shoulder")
    ),
    "lower-body": ("r_hip", "l_hip", "r_knee", "l_knee", "r_ankle", "l_ankle"),
    "upper-body": ("head", "r_shoulder", "l_shoulder", "r_elbow", "l_elbow", "r_wrist", "l_wrist"),
}

# Capsule body model for depth occlusion: (joint a, joint b, radius in torso units).  The
# names "neck" and "pelvis" are the shoulder and hip midpoints.
_RS, _LS = JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]
_RH, _LH = JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]

_CAPSULES = (
    ("neck", "pelvis", 0.22),
    ("r_shoulder", "r_hip", 0.14),
    ("l_shoulder", "l_hip", 0.14),
    ("r_shoulder", "l_shoulder", 0.10),
    ("r_hip", "l_hip", 0.12),
    ("r_shoulder", "r_elbow", 0.06),
    ("r_elbow", "r_wrist", 0.05),
    ("l_shoulder", "l_elbow", 0.06),
    ("l_elbow", "l_wrist", 0.05),
    ("r_hip", "r_knee", 0.09),
    ("r_knee", "r_ankle", 0.06),
    ("l_hip", "l_knee", 0.09),
    ("l_knee", "l_ankle", 0.06),
    ("head", "head", 0.15),
)


class RenderTruth(NamedTuple):
    """Ground truth of a rendered video.

    Attributes:
        positions: ``(frames, 13, 2)`` image positions ``[x, y]`` (px, y down) of every
            joint, visible or not.
        visible: ``(frames, 13)`` bool, the dot was drawn.
        spurious: ``(frames, k, 2)`` positions of the extra (non-joint) dots drawn.
        fps: frame rate (Hz).
    """

    positions: np.ndarray
    visible: np.ndarray
    spurious: np.ndarray
    fps: float

    def trajectory(self) -> Trajectory:
        """Visible positions as an image-coordinate :class:`Trajectory` (NaN = hidden)."""
        pos = np.where(self.visible[..., None], self.positions, np.nan)
        return Trajectory.from_array(pos, fps=self.fps, units="px", coords="image")


# --------------------------------------------------------------------------- phase
@functools.cache
def _ankle_lead() -> float:
    """Phase (cycles) of the fundamental of the ankle separation of the default walker."""
    import jax

    from ..core.params import WalkerParams
    from ..model.walker import positions_at_phase

    phis = np.arange(360) / 360.0
    pos = np.asarray(jax.vmap(lambda f: positions_at_phase(WalkerParams(), f))(phis))
    d = pos[:, JOINT_INDEX["r_ankle"], 0] - pos[:, JOINT_INDEX["l_ankle"], 0]
    return float(np.angle(np.exp(-2j * np.pi * phis) @ d) / (2 * np.pi))


def gait_phase(traj3d: Trajectory) -> np.ndarray:
    """Gait phase (cycles, increasing) of each frame, estimated from the ankles.

    Phase 0 is right-foot-forward double support.  The forward (x) separation of the
    right and left ankles is periodic; its fundamental is matched to that of the default
    (Table 3) walker, so a synthesized walker's phase comes back within ~0.01 cycle.
    """
    pos = np.asarray(traj3d.canonical().positions, float)
    d = pos[:, JOINT_INDEX["r_ankle"], 0] - pos[:, JOINT_INDEX["l_ankle"], 0]
    t = np.asarray(traj3d.times, float)
    ok = np.isfinite(d)
    if ok.sum() < 4:
        raise GaitfitError("cannot estimate the gait phase: the ankles are missing; pass phase=")
    d, tt = d[ok] - d[ok].mean(), t[ok]
    span = max(tt[-1] - tt[0], 1e-9)
    freqs = np.linspace(0.5 / span, 4.0, 4000)
    z = np.exp(-2j * np.pi * freqs[:, None] * tt[None, :]) @ d
    f0 = freqs[np.argmax(np.abs(z))]
    fine = np.linspace(f0 - 0.002, f0 + 0.002, 81)
    z = np.exp(-2j * np.pi * fine[:, None] * tt[None, :]) @ d
    f = fine[np.argmax(np.abs(z))]
    zz = np.exp(-2j * np.pi * f * tt) @ d
    phi0 = np.angle(zz) / (2 * np.pi) - _ankle_lead()
    return f * t + phi0


def cutting_schedule(phase_deg) -> np.ndarray:
    """Cutting (1978b) visibility schedule, ``(..., 13)`` bool, phase in degrees.

    Appendix A of the thesis ("Joints Seen in Many But Not All Frames"), with Cutting's
    ``i`` (degrees of the cycle, 0 = right foot forward) equal to ``phase * 360``.
    Head and the right shoulder, elbow, wrist, knee and ankle are always drawn.  The left
    shoulder and left hip, which Cutting never drew, are drawn always here, so that every
    joint is present.  The scheduled joints are those of
    :func:`gaitfit.model.cutting.cutting_visibility`.
    """
    i = np.mod(np.asarray(phase_deg, float), 360.0)
    vis = np.ones(i.shape + (13,), bool)
    sched = cutting_visibility(i)
    for j in ("l_ankle", "l_knee", "r_hip", "l_wrist", "l_elbow"):
        vis[..., JOINT_INDEX[j]] = sched[..., JOINT_INDEX[j]]
    return vis


# --------------------------------------------------------------------------- placement
class Placement(NamedTuple):
    """How a 3D trajectory is put in front of the camera (:func:`placement`).

    Attributes:
        basis: ``(3, 3)``, columns the walker's forward, up and right unit vectors in
            the data's coordinates; ``positions @ basis`` is the body world frame
            (x forward, y up, z right) of :mod:`gaitfit.model.camera`.
        factor: render units per data unit (the camera's ``scale`` is pixels per
            render unit; 1 for torso-unit data).
        mirrored: the data's coordinate system is left-handed (its ``r_`` joints lie on
            the left of forward x up); ``basis`` then includes the reflection that puts
            them on the walker's right.
        torso: median torso length (shoulder midpoint to hip midpoint) in data units.
    """

    basis: np.ndarray
    factor: float
    mirrored: bool
    torso: float


def _snap(v: np.ndarray, deg: float) -> np.ndarray:
    k = int(np.argmax(np.abs(v)))
    if abs(v[k]) > np.cos(np.deg2rad(deg)) * np.linalg.norm(v):
        return np.sign(v[k]) * np.eye(3)[k]
    return v / np.linalg.norm(v)


def placement(traj3d: Trajectory, camera: Camera, *, scale=None, follow: bool = True):
    """Orientation and scale that put any 3D walker in view (:class:`Placement`).

    Up and forward are read off the joints (:func:`gaitfit.core.bodyframe.side_basis`:
    up = ankles -> head, forward = the mean hip velocity or, on a treadmill, the ankles'
    swing axis), each snapped to a coordinate axis within 5 deg (up) and 2 deg
    (forward), so a walker already in the body world frame is left exactly as it is;
    right = forward x up (mirrored when the data's ``r_`` joints say otherwise).
    Scale: ``scale`` pixels per data unit if given; else data in ``"torso"`` units keep
    ``camera.scale`` pixels per unit; other units are measured in torsos (the median
    shoulder-midpoint to hip-midpoint distance) and drawn at ``camera.scale`` pixels per
    torso, shrunk if needed so that the followed figure fills at most 90 % of the image.
    """
    pos = _check_traj(traj3d)
    B = side_basis(pos)
    fwd = _snap(B[:, 0], 2.0)
    up = _snap(B[:, 1], 5.0)
    fwd = fwd - (fwd @ up) * up
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lat = np.nanmean(
            (pos[:, _RS] - pos[:, _LS]) + (pos[:, _RH] - pos[:, _LH]), axis=0
        )  # the walker's own right, summed over shoulders and hips
        neck = 0.5 * (pos[:, _RS] + pos[:, _LS])
        pelvis = 0.5 * (pos[:, _RH] + pos[:, _LH])
        torso = float(np.nanmedian(np.linalg.norm(neck - pelvis, axis=-1)))
    mirrored = bool(np.all(np.isfinite(lat)) and lat @ right < 0)
    if mirrored:
        right = -right
    basis = np.stack([fwd, up, right], axis=1)
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise GaitfitError(f"scale must be a positive number of pixels per unit, got {scale}")
        factor = float(scale) / float(camera.scale)
    elif traj3d.units == "torso":
        factor = 1.0
    else:
        if not (np.isfinite(torso) and torso > 0):
            raise GaitfitError(
                "cannot measure the torso (shoulders and hips missing) to scale the walker; "
                "pass --scale PX (scale= in Python: pixels per data unit)"
            )
        factor = 1.0 / torso
        if follow:  # keep the followed figure within 90 % of the image
            q = pos @ basis * factor
            tg = 0.5 * (q[:, _RH] + q[:, _LH])
            img = np.asarray(project(camera, q, tg[:, None, :]), float)
            w, h = camera.image_size
            c = np.array([(w - 1) / 2, (h - 1) / 2])
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                ext = np.nanmax(np.abs(img - c).reshape(-1, 2), axis=0)
            room = 0.45 * np.array([w, h])
            if np.all(np.isfinite(ext)) and np.any(ext > room):
                factor *= float(np.min(room / np.maximum(ext, 1e-9)))
    return Placement(basis=basis, factor=float(factor), mirrored=mirrored, torso=torso)


# --------------------------------------------------------------------------- truth
def _check_traj(traj3d) -> np.ndarray:
    if not isinstance(traj3d, Trajectory):
        raise GaitfitError("render needs a gaitfit Trajectory; read the file with gaitfit.io")
    if traj3d.dim != 3:
        raise GaitfitError("render needs a 3D trajectory (x, y, z); a 2D one cannot be viewed")
    if traj3d.n_frames < 1:
        raise GaitfitError("the trajectory has no frames; nothing to render")
    return np.asarray(traj3d.canonical().positions, float)


def _targets(pos: np.ndarray, camera: Camera, follow: bool, target=None) -> np.ndarray:
    """Per-frame camera target (render frame): the pelvis if following, else ``target``
    (the camera's, placed like the data) or the mean pelvis."""
    if follow:
        pel = np.nanmean(pos[:, [JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]]], axis=1)
        if not np.all(np.isfinite(pel)):
            good = np.isfinite(pel).all(1)
            if not good.any():
                raise GaitfitError("cannot follow the walker: the hips are missing; follow=False")
            for k in range(3):
                pel[:, k] = np.interp(np.arange(len(pel)), np.nonzero(good)[0], pel[good, k])
        return pel
    if target is not None:
        return np.broadcast_to(np.asarray(target, float), (pos.shape[0], 3)).copy()
    # fixed camera: the mean pelvis position of the whole sequence
    pel = np.nanmean(pos[:, [JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]]], axis=(0, 1))
    return np.broadcast_to(pel, (pos.shape[0], 3)).copy()


def _depth_visibility(pos, camera, targets, img) -> np.ndarray:
    """``(T, 13)`` True where no body capsule lies in front of the joint."""
    neck = 0.5 * (pos[:, JOINT_INDEX["r_shoulder"]] + pos[:, JOINT_INDEX["l_shoulder"]])
    pelvis = 0.5 * (pos[:, JOINT_INDEX["r_hip"]] + pos[:, JOINT_INDEX["l_hip"]])
    named = {"neck": (neck, None), "pelvis": (pelvis, None)}

    def get3(n):
        return named[n][0] if n in named else pos[:, JOINT_INDEX[n]]

    # torso length in world units (for the capsule radii)
    torso = np.nanmedian(np.linalg.norm(neck - pelvis, axis=-1))
    dep = np.asarray(depth(camera, pos, targets[:, None, :]))  # (T, 13)
    scale_px = float(camera.scale)
    vis = np.ones(pos.shape[:2], bool)
    for a, b, r in _CAPSULES:
        A3, B3 = get3(a), get3(b)
        A2 = np.asarray(project(camera, A3, targets))
        B2 = np.asarray(project(camera, B3, targets))
        dA = np.asarray(depth(camera, A3, targets))
        dB = np.asarray(depth(camera, B3, targets))
        AB = B2 - A2
        L2 = np.maximum((AB**2).sum(-1), 1e-12)
        u = ((img - A2[:, None]) * AB[:, None]).sum(-1) / L2[:, None]
        u = np.clip(u, 0.0, 1.0)
        closest = A2[:, None] + u[..., None] * AB[:, None]
        dist = np.linalg.norm(img - closest, axis=-1)
        dax = dA[:, None] + u * (dB - dA)[:, None]
        rad_px = r * torso * scale_px
        hide = (dist < rad_px) & (dep > dax + 0.5 * r * torso)
        own = [JOINT_INDEX[n] for n in (a, b) if n in JOINT_INDEX]
        if a == "neck":
            own = []
        hide[:, own] = False
        vis &= ~hide
    return vis


def _mask_vector(mask) -> np.ndarray:
    if mask is None:
        return np.ones(13, bool)
    if isinstance(mask, str):
        if mask not in MASK_PRESETS:
            raise GaitfitError(
                f"unknown mask preset {mask!r}; use one of {', '.join(MASK_PRESETS)}"
            )
        shown = MASK_PRESETS[mask]
        return np.array([j in shown for j in JOINTS])
    m = np.asarray(mask, bool)
    if m.shape != (13,):
        raise GaitfitError("mask must be a preset name or 13 booleans (one per joint)")
    return m


def render_truth(
    traj3d: Trajectory,
    camera: Camera,
    *,
    follow: bool = True,
    occlusion: str = "none",
    mask=None,
    phase=None,
    drop: float = 0.0,
    spurious: int = 0,
    seed: int = 0,
    scale: float | None = None,
) -> RenderTruth:
    """Image positions (px, x right, y down) and visibility of every joint, every frame.

    Any 3D trajectory, any units and orientation: it is turned and scaled into view by
    :func:`placement` (``scale``: pixels per data unit, else automatic).  Raises
    :class:`~gaitfit.errors.GaitfitError` when no joint of any frame would land in the
    image (never a blank video).

    ``follow``: keep the pelvis at the image centre (else a fixed camera at
    ``camera.target`` or the mean pelvis).  ``occlusion``: ``"none"``, ``"depth"``,
    ``"cutting"`` (:func:`cutting_schedule`; the left shoulder and left hip, never drawn by
    Cutting, are always visible here).  ``phase``: gait phase per frame in cycles (for ``"cutting"``; default
    estimated by :func:`gait_phase`).  ``drop``: fraction of dots removed at random;
    ``spurious``: extra dots per frame at random places near the walker.
    """
    pos = _check_traj(traj3d)
    if occlusion not in ("none", "depth", "cutting"):
        raise GaitfitError(f"occlusion must be 'none', 'depth' or 'cutting', got {occlusion!r}")
    if not 0.0 <= float(drop) < 1.0:
        raise GaitfitError(f"drop must be a fraction in [0, 1), got {drop}")
    T = pos.shape[0]
    pl = placement(traj3d, camera, scale=scale, follow=follow)
    pos = (pos @ pl.basis) * pl.factor  # body world frame, render units
    target = (
        None if camera.target is None else (np.asarray(camera.target, float) @ pl.basis) * pl.factor
    )
    tg = _targets(pos, camera, follow, target)
    img = np.asarray(project(camera, pos, tg[:, None, :]), float)
    vis = np.all(np.isfinite(img), axis=-1)
    if occlusion == "depth":
        vis &= _depth_visibility(pos, camera, tg, img)
    elif occlusion == "cutting":
        body = traj3d.canonical().with_positions(pos)
        ph = gait_phase(body) if phase is None else np.asarray(phase, float)
        if ph.shape != (T,):
            raise GaitfitError(f"phase must have one value per frame ({T}), got {ph.shape}")
        vis &= cutting_schedule(360.0 * ph)
    vis &= _mask_vector(mask)[None, :]
    rng = np.random.default_rng(seed)
    if drop > 0:
        vis &= rng.random(vis.shape) >= drop
    w, h = camera.image_size
    inside = (img[..., 0] > -0.5) & (img[..., 0] < w - 0.5)
    inside &= (img[..., 1] > -0.5) & (img[..., 1] < h - 0.5)
    if not inside.any():
        raise GaitfitError(
            f"nothing would be on screen: no joint of any frame lands in the {w}x{h} image "
            f"(data in {traj3d.units!r} units); pass --scale PX (scale= in Python: pixels per data unit), a larger "
            "image size, or follow the walker"
        )
    vis &= inside
    sp = np.zeros((T, int(spurious), 2))
    if spurious:
        lo = np.nanmin(np.where(vis[..., None], img, np.nan), axis=1)
        hi = np.nanmax(np.where(vis[..., None], img, np.nan), axis=1)
        lo = np.where(np.isfinite(lo), lo, 0.0) - 20
        hi = np.where(np.isfinite(hi), hi, [w - 1, h - 1]) + 20
        lo = np.clip(lo, 4, None)
        hi = np.minimum(np.maximum(hi, lo + 1), [w - 5, h - 5])
        u = rng.random((T, int(spurious), 2))
        sp = lo[:, None, :] + u * (hi - lo)[:, None, :]
    img = np.where(np.isfinite(img), img, 0.0)
    return RenderTruth(positions=img, visible=vis, spurious=sp, fps=float(traj3d.fps))


# --------------------------------------------------------------------------- frames
def _draw(frame: np.ndarray, centres: np.ndarray, sigma: float, amplitude: float) -> None:
    """Add pixel-integrated Gaussian dots (in place, float image)."""
    h, w = frame.shape
    rad = int(np.ceil(4.0 * sigma + 1))
    norm = amplitude * 2.0 * np.pi * sigma**2
    s = np.sqrt(2.0) * sigma
    for cx, cy in centres:
        x0, x1 = max(int(np.floor(cx)) - rad, 0), min(int(np.floor(cx)) + rad + 2, w)
        y0, y1 = max(int(np.floor(cy)) - rad, 0), min(int(np.floor(cy)) + rad + 2, h)
        if x0 >= x1 or y0 >= y1:
            continue
        ex = np.arange(x0, x1 + 1) - 0.5 - cx
        ey = np.arange(y0, y1 + 1) - 0.5 - cy
        gx = 0.5 * np.diff(erf(ex / s))
        gy = 0.5 * np.diff(erf(ey / s))
        frame[y0:y1, x0:x1] += norm * gy[:, None] * gx[None, :]


def render_frames(
    traj3d: Trajectory,
    camera: Camera,
    *,
    dot_sigma: float = 2.0,
    amplitude: float = 200.0,
    background: float = 0.0,
    noise_sd: float = 0.0,
    follow: bool = True,
    occlusion: str = "none",
    mask=None,
    phase=None,
    drop: float = 0.0,
    spurious: int = 0,
    seed: int = 0,
    scale: float | None = None,
    truth: RenderTruth | None = None,
) -> Iterator[np.ndarray]:
    """Yield ``(height, width)`` uint8 frames of the point-light walker.

    ``dot_sigma`` (px), ``amplitude`` and ``background`` (8-bit levels), ``noise_sd``
    (8-bit levels, Gaussian).  Other options as in :func:`render_truth` (pass ``truth``
    to reuse one already computed).  Frames are generated lazily.
    """
    if not (np.isfinite(dot_sigma) and dot_sigma > 0.2):
        raise GaitfitError(f"dot_sigma must be > 0.2 px, got {dot_sigma}")
    if not (np.isfinite(noise_sd) and noise_sd >= 0):
        raise GaitfitError(f"noise_sd must be >= 0, got {noise_sd}")
    if truth is None:
        truth = render_truth(
            traj3d,
            camera,
            follow=follow,
            occlusion=occlusion,
            mask=mask,
            phase=phase,
            drop=drop,
            spurious=spurious,
            seed=seed,
            scale=scale,
        )
    w, h = camera.image_size
    rng = np.random.default_rng(seed + 1)
    for t in range(truth.positions.shape[0]):
        frame = np.full((h, w), float(background))
        pts = np.concatenate([truth.positions[t][truth.visible[t]], truth.spurious[t]])
        _draw(frame, pts, float(dot_sigma), float(amplitude))
        if noise_sd > 0:
            frame += rng.normal(0.0, noise_sd, frame.shape)
        yield np.clip(np.rint(frame), 0, 255).astype(np.uint8)


def render_video(
    traj3d: Trajectory,
    camera: Camera | None = None,
    out_path=None,
    *,
    fps: float | None = None,
    azimuth: float | None = None,
    elevation: float | None = None,
    size: tuple[int, int] | None = None,
    noise: float | None = None,
    codec: str | None = None,
    truth_path=None,
    **kwargs,
) -> RenderTruth:
    """Render to a video file (written atomically) and return its :class:`RenderTruth`.

    The container follows ``out_path``'s suffix: ``.mp4`` (codec ``mp4v``), ``.avi``
    (``MJPG``; pass ``codec="FFV1"`` for lossless), ``.mkv`` (``FFV1``, lossless).
    ``azimuth``/``elevation`` (deg), ``size`` ``(width, height)`` px and ``noise`` (sd,
    8-bit levels) override the camera and ``noise_sd`` (the CLI's options).  ``fps``
    defaults to the trajectory's.  ``truth_path`` (``.npz``): also save the truth there.
    Other keywords go to :func:`render_frames`.
    """
    if out_path is None:
        raise GaitfitError("render_video needs an output path (--out VIDEO)")
    out_path = Path(out_path)
    cam = camera if camera is not None else Camera(azimuth_deg=0.0, image_size=(640, 480))
    over = {}
    if azimuth is not None:
        over["azimuth_deg"] = float(azimuth)
    if elevation is not None:
        over["elevation_deg"] = float(elevation)
    if size is not None:
        wh = tuple(int(v) for v in size)
        if len(wh) != 2:
            raise GaitfitError(f"size must be WIDTH x HEIGHT, got {size}")
        over["image_size"] = wh
    if over:
        cam = Camera(
            azimuth_deg=over.get("azimuth_deg", cam.azimuth_deg),
            elevation_deg=over.get("elevation_deg", cam.elevation_deg),
            scale=cam.scale,
            image_size=over.get("image_size", cam.image_size),
            projection=cam.projection,
            distance=cam.distance,
            target=cam.target,
        )
    if noise is not None:
        kwargs["noise_sd"] = float(noise)
    fps = float(traj3d.fps if fps is None else fps)
    if not (np.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps must be a positive number, got {fps}")
    codec = resolve_codec(out_path, codec)
    truth = render_truth(
        traj3d,
        cam,
        **{
            k: kwargs[k]
            for k in ("follow", "occlusion", "mask", "phase", "drop", "spurious", "seed", "scale")
            if k in kwargs
        },
    )
    frames = render_frames(traj3d, cam, truth=truth, **kwargs)
    write_video(out_path, frames, fps=fps, size=cam.image_size, codec=codec)
    if truth_path is not None:
        with atomic_path(truth_path, suffix=".npz") as tp:
            with open(tp, "wb") as fh:
                np.savez(
                    fh,
                    positions=truth.positions,
                    visible=truth.visible,
                    spurious=truth.spurious,
                    fps=truth.fps,
                    joints=np.array(JOINTS),
                )
    return truth
