"""The thesis's five actor models driven by the motion model, rendered shaded.

Actor Model 1 is the point-light display (``"points"``: the 13 joints as white discs);
2 the male figure (``"figure"``), 3 the flour sack (``"sack"``), 4 the tea pot
(``"teapot"``), 5 the broom (``"broom"``) -- the numbering of Figures 9-13.  Any
``WalkerParams``, fitted walker or 3D trajectory of the 13 joints drives them
(:func:`gaitfit.stimuli.rig.rig_from`).

The view is the thesis's by default: "The observer's position is at a 45 degree angle to
right front of the model ... The model remains centered within the observer's field of
vision throughout the complete walk cycle": the camera follows a straight-line fit of the
center of moment's path (the walk's progression, so the bounce and sway stay visible)
and is scaled so the walker's height fills ``fit_height`` of the image.
"""

from __future__ import annotations

import numpy as np

from ..core.params import WalkerParams
from ..errors import GaitfitError
from ..model.camera import Camera
from . import mesh as M
from .controls import apply_control
from .raster import draw_discs, rasterize, view_params
from .rig import Rig, rig_from

__all__ = ["ACTORS", "ACTOR_MODELS", "actor_mesh", "actor_vertices", "render_actor",
           "camera_targets"]  # fmt: skip

#: Actor names and the thesis's Actor Model numbers (Figures 9-13).
ACTOR_MODELS = {"points": 1, "figure": 2, "sack": 3, "teapot": 4, "broom": 5}
ACTORS: tuple[str, ...] = tuple(ACTOR_MODELS)
_BUILDERS = {"figure": M.figure_mesh, "sack": M.sack_mesh, "teapot": M.teapot_mesh,
             "broom": M.broom_mesh}  # fmt: skip


def _check_actor(actor: str) -> str:
    a = str(actor).strip().lower()
    if a not in ACTOR_MODELS:
        raise GaitfitError(f"unknown actor {actor!r}; use one of {', '.join(ACTORS)}")
    return a


def actor_mesh(actor: str, rig: Rig) -> M.Mesh:
    """The bind-pose mesh of ``actor`` sized to ``rig``'s walker."""
    a = _check_actor(actor)
    if a == "points":
        raise GaitfitError("the point-light actor has no mesh; it draws the joints")
    return _BUILDERS[a](rig.dims)


def actor_vertices(actor: str, rig: Rig) -> tuple[M.Mesh, np.ndarray]:
    """The mesh and its world vertices ``(T, V, 3)`` for every frame of ``rig``."""
    mesh = actor_mesh(actor, rig)
    return mesh, M.skin(mesh, rig, M.bind_origins(rig.dims))


def camera_targets(rig: Rig, velocity=None) -> np.ndarray:
    """``(T, 3)`` per-frame look-at points at the walker's mid height that move with its
    progression: ``velocity`` (world units per frame, x and z) if known (a synthesized
    walker: exactly ``2 step / period``, so a whole cycle loops seamlessly), else a
    least-squares line through the Cm path."""
    T = rig.n_frames
    t = np.arange(T, dtype=float)
    tgt = np.empty((T, 3))
    for k in (0, 2):
        if velocity is not None:
            v = float(velocity[0 if k == 0 else 1])
            tgt[:, k] = v * t + np.mean(rig.cm[:, k] - v * t)
        elif T > 1:
            a, b = np.polyfit(t, rig.cm[:, k], 1)
            tgt[:, k] = a * t + b
        else:
            tgt[:, k] = rig.cm[:, k]
    j = rig.joints
    top = j[:, 0, 1].max() + 0.25 * rig.torso
    bottom = j[:, -2:, 1].min() - 0.05 * rig.torso
    tgt[:, 1] = 0.5 * (top + bottom)
    return tgt


def _fit_scale(rig: Rig, height_px: int, fit_height: float) -> float:
    j = rig.joints
    span = (j[:, 0, 1].max() + 0.3 * rig.torso) - (j[:, -2:, 1].min() - 0.1 * rig.torso)
    return fit_height * height_px / span


def render_actor(
    source,
    camera: Camera | None = None,
    *,
    actor: str = "figure",
    size: tuple[int, int] | None = None,
    azimuth: float | None = None,
    elevation: float | None = None,
    fps: float = 30.0,
    cycles: float = 1.0,
    times=None,
    fit_height: float | None = 0.85,
    dot_radius: float = 0.045,
    follow: bool = True,
    control: str | None = None,
    mask_dots: int = 13,
    seed: int = 0,
    return_truth: bool = False,
    chunk: int = 64,
):
    """Render an actor driven by ``source``: ``(T, H, W)`` uint8 frames (background 0).

    Args:
        source: ``WalkerParams`` (synthesized at ``fps``/``cycles`` or ``times``), a 3D
            ``Trajectory`` or a ``(T, 13, 3)`` array, or a :class:`~gaitfit.stimuli.rig.Rig`.
        camera: azimuth, elevation, projection, size (and scale when ``fit_height`` is
            None); default the thesis's observer, azimuth 45, 640 x 480.
        actor: ``points``, ``figure``, ``sack``, ``teapot`` or ``broom``.
        size, azimuth, elevation: override the camera's.
        fit_height: scale so the walker's height fills this fraction of the image (and a
            perspective camera's ``distance`` counts torso lengths); None keeps
            ``camera.scale`` (pixels per world unit).
        dot_radius: point-light disc radius, torso units.
        follow: keep the walker centred (:func:`camera_targets`; a ``WalkerParams``
            source is followed at its exact speed, so a whole cycle loops); False uses
            ``camera.target`` (or the origin).
        control: ``scrambled``, ``inverted`` or ``masked`` (:mod:`gaitfit.stimuli.controls`;
            scrambled and masked are point-light controls, inverted works for every actor).
        mask_dots, seed: the masked control's extra dots and the random seed.
        return_truth: also return a dict with the camera scale, the per-frame targets and
            the control's truth.
        chunk: frames skinned at once (memory).
    """
    a = _check_actor(actor)
    velocity = None
    if isinstance(source, WalkerParams):
        # the progression is known exactly: 2 steps per period (body world x)
        dt = 1.0 / float(fps) if times is None else float(np.mean(np.diff(times)))
        velocity = (2 * float(source.step) * float(source.torso_length)
                    / float(source.period_s) * dt, 0.0)  # fmt: skip
    rig = source if isinstance(source, Rig) else rig_from(source, fps=fps, cycles=cycles,
                                                           times=times)  # fmt: skip
    cam = camera if camera is not None else Camera(azimuth_deg=45.0)
    w, h = (int(v) for v in (size if size is not None else cam.image_size))
    if w < 8 or h < 8:
        raise GaitfitError(f"image size {w}x{h} is too small; use at least 8x8 pixels")
    cam = Camera(
        azimuth_deg=float(cam.azimuth_deg if azimuth is None else azimuth),
        elevation_deg=float(cam.elevation_deg if elevation is None else elevation),
        scale=float(cam.scale) if fit_height is None else _fit_scale(rig, h, fit_height),
        image_size=(w, h),
        projection=cam.projection,
        distance=float(cam.distance) * (rig.torso if fit_height is not None else 1.0),
        target=cam.target,
    )
    vp = view_params(cam)
    if follow:
        targets = camera_targets(rig, velocity)
    else:
        t0 = np.zeros(3) if cam.target is None else np.asarray(cam.target, float)
        targets = np.broadcast_to(t0, (rig.n_frames, 3))
    frames = np.zeros((rig.n_frames, h, w), np.uint8)
    if control is not None and a != "points" and str(control).strip().lower() != "inverted":
        raise GaitfitError(
            f"the {control} control is for point lights; use actor 'points' (only 'inverted' "
            "applies to every actor)"
        )
    dots, ctruth = apply_control(rig.joints, control, seed=seed, mask_dots=mask_dots)
    truth = {"actor": a, "actor_model": ACTOR_MODELS[a], "scale_px_per_unit": vp.scale,
             "targets": targets.tolist(), "azimuth_deg": float(cam.azimuth_deg),
             "elevation_deg": float(cam.elevation_deg), "size": [w, h], **ctruth}  # fmt: skip
    if a == "points":
        r_px = max(dot_radius * rig.torso * vp.scale, 1.5)
        truth["dot_radius_px"] = r_px
        for i in range(rig.n_frames):
            buf = draw_discs(vp, dots[i], targets[i], r_px)
            frames[i] = (255 * buf).reshape(h, w).astype(np.uint8)
        return (frames, truth) if return_truth else frames
    mirror = ctruth.get("mirror_y")
    mesh = actor_mesh(a, rig)
    origins = M.bind_origins(rig.dims)
    for c0 in range(0, rig.n_frames, chunk):
        sub = Rig(R=rig.R[c0 : c0 + chunk], o=rig.o[c0 : c0 + chunk],
                  joints=rig.joints[c0 : c0 + chunk], cm=rig.cm[c0 : c0 + chunk],
                  torso=rig.torso, dims=rig.dims, fps=rig.fps)  # fmt: skip
        verts = M.skin(mesh, sub, origins)
        if mirror is not None:
            verts[..., 1] = 2 * mirror - verts[..., 1]
        for k in range(verts.shape[0]):
            img = rasterize(vp, verts[k], mesh.faces, mesh.albedo, targets[c0 + k])
            frames[c0 + k] = np.rint(255 * img).reshape(h, w).astype(np.uint8)
    return (frames, truth) if return_truth else frames
