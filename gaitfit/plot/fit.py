"""A fit against its data: :func:`plot_fit`, :func:`plot_residuals`, :func:`animate_fit`.

``fit_result`` is a :class:`~gaitfit.fitting.FitResult` (its ``predicted``
positions, ``units`` and ``rms_residual``); 3D data and fit are both seen from the
data's side view (:func:`gaitfit.core.bodyframe.side_basis`), 2D image data with y
flipped up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.bodyframe import side_basis
from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError
from ..io.atomic import atomic_path
from .common import SKELETON, joint_colour, joint_xy, new_axes, quiet

__all__ = ["plot_fit", "plot_residuals", "animate_fit"]

_J = JOINT_INDEX


def _aligned(data_traj: Trajectory, fit_result):
    """Observed and predicted ``(frames, 13, dim)`` on the fitted frames, and times."""
    pred = getattr(fit_result, "predicted", None)
    if pred is None:
        raise GaitfitError("this fit result has no predicted positions to plot")
    data_traj = data_traj.canonical()
    obs = np.asarray(data_traj.positions, float)
    times = np.asarray(data_traj.times, float)
    pred = np.asarray(pred, float)
    if obs.shape[2] != pred.shape[2]:
        raise GaitfitError(
            f"data are {obs.shape[2]}D but the fit is {pred.shape[2]}D; pass the trajectory "
            "that was fitted"
        )
    if obs.shape[0] != pred.shape[0]:  # long recordings are fitted every k-th frame
        k = max(1, int(math.ceil(obs.shape[0] / pred.shape[0])))
        obs, times = obs[::k][: pred.shape[0]], times[::k][: pred.shape[0]]
        pred = pred[: obs.shape[0]]
    return obs, pred, times


def _project_pair(data_traj: Trajectory, obs: np.ndarray, pred: np.ndarray):
    """Side views of observed and predicted in one common basis (that of the data)."""
    if obs.shape[2] == 2:
        s = -1.0 if data_traj.coords == "image" else 1.0
        return obs * [1.0, s], pred * [1.0, s]
    B = side_basis(obs)
    return obs @ B, pred @ B


def plot_fit(
    data_traj: Trajectory,
    fit_result,
    *,
    joints: Sequence[str] | None = None,
    coord: str = "forward",
    ax=None,
):
    """Data (dots) and fitted model (lines) per joint, one trace per joint, stacked.

    ``coord``: ``"forward"`` or ``"up"`` of the side view (for 2D data: image x or -y).
    Each joint's linear trend in time (the walk's progression) is removed from both.
    """
    if coord not in ("forward", "up"):
        raise GaitfitError(f"coord must be 'forward' or 'up', got {coord!r}")
    ax = new_axes(ax, (7.0, 6.0))
    obs, pred, times = _aligned(data_traj, fit_result)
    qo, qp = _project_pair(data_traj, obs, pred)
    c = 0 if coord == "forward" else 1
    names = list(joints) if joints is not None else list(JOINTS)
    traces = []
    for name in names:
        y_o, y_p = qo[:, _J[name], c], qp[:, _J[name], c]
        ok = np.isfinite(y_o)
        if ok.sum() >= 2:
            a, b = np.polyfit(times[ok], y_o[ok], 1)
            trend = a * times + b
        else:
            trend = np.zeros_like(times)
        traces.append((name, y_o - trend, y_p - trend))
    spans = [np.nanmax(np.abs(np.r_[o, p])) for _, o, p in traces if np.any(np.isfinite(o))]
    gap = 2.2 * (max(spans) if spans else 1.0)
    for k, (name, o, p) in enumerate(traces):
        off = -k * gap
        col = joint_colour(name)
        ax.plot(times, o + off, ".", ms=2.5, color=col, alpha=0.7)
        ax.plot(times, p + off, "-", lw=1.0, color="k")
    ax.set_yticks([-k * gap for k in range(len(traces))], [t[0] for t in traces])
    ax.set_xlabel("time (s)")
    units = getattr(fit_result, "units", data_traj.units)
    ax.set_title(f"fit (line) vs data (dots), {coord} coordinate, trend removed ({units})")
    return ax


def plot_residuals(data_traj: Trajectory, fit_result, *, kind: str = "joint", ax=None):
    """Residual distance |fit - data|: RMS per joint (``kind="joint"``, bars) or over the
    joints per frame (``kind="time"``); the dashed line is the overall RMS."""
    if kind not in ("joint", "time"):
        raise GaitfitError(f"kind must be 'joint' or 'time', got {kind!r}")
    ax = new_axes(ax, (6.0, 3.0))
    obs, pred, times = _aligned(data_traj, fit_result)
    err2 = np.sum((pred - obs) ** 2, axis=-1)  # NaN where either is missing
    units = getattr(fit_result, "units", data_traj.units)
    with np.errstate(invalid="ignore"), quiet():
        if kind == "joint":
            rms = np.sqrt(np.nanmean(err2, axis=0))
            ax.bar(np.arange(13), np.nan_to_num(rms), color=[joint_colour(j) for j in JOINTS])
            ax.set_xticks(np.arange(13), JOINTS, rotation=60, ha="right", fontsize=8)
        else:
            ax.plot(times, np.sqrt(np.nanmean(err2, axis=1)), "-", lw=1.0, color="k")
            ax.set_xlabel("time (s)")
    overall = getattr(fit_result, "rms_residual", None)
    if overall is None or not np.isfinite(overall):
        overall = float(np.sqrt(np.nanmean(err2)))
    ax.axhline(overall, ls="--", lw=1.0, color="0.4", label=f"overall RMS {overall:.3g} {units}")
    ax.set_ylabel(f"RMS residual ({units})")
    ax.legend(loc="upper right", fontsize=8, frameon=False)
    ax.set_title("residuals")
    return ax


def animate_fit(
    data_traj: Trajectory,
    fit_result,
    out,
    *,
    fps: float | None = None,
    max_frames: int = 120,
    dpi: int = 72,
) -> Path:
    """Write the point-light data (left) and the fitted figure (right) side by side as an
    animated GIF (``.gif``, Pillow) or MP4 (``.mp4``, ffmpeg if present, else OpenCV).

    At most ``max_frames`` frames (evenly subsampled); the walker is kept centred.  Written
    atomically; returns the path.
    """
    from matplotlib import animation
    from matplotlib.figure import Figure

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise GaitfitError(f"{out}: animations are written as .gif or .mp4")
    obs, pred, times = _aligned(data_traj, fit_result)
    qo, qp = _project_pair(data_traj, obs, pred)
    n = qo.shape[0]
    idx = np.unique(np.linspace(0, n - 1, min(n, int(max_frames))).round().astype(int))
    rate = fps or (len(idx) / max(times[idx[-1]] - times[idx[0]], 1e-9) if len(idx) > 1 else 10)
    with quiet():
        centre = np.nanmean(np.where(np.isfinite(qp), qp, qo), axis=1)
    centre = np.where(np.isfinite(centre), centre, 0.0)
    ro, rp = qo - centre[:, None], qp - centre[:, None]
    ext = np.nanmax(np.abs(np.concatenate([ro[idx], rp[idx]]).reshape(-1, 2)), axis=0)
    ext = np.where(np.isfinite(ext) & (ext > 0), ext, 1.0) * 1.1

    fig = Figure(figsize=(6.4, 3.6), dpi=dpi)
    axes = fig.subplots(1, 2)
    for a, title in zip(axes, ("point-light data", "fitted walker"), strict=True):
        a.set_facecolor("black")
        a.set_xlim(-ext[0], ext[0])
        a.set_ylim(-ext[1], ext[1])
        a.set_aspect("equal")
        a.set_xticks([])
        a.set_yticks([])
        a.set_title(title, fontsize=10)
    dots = axes[0].scatter([], [], s=14, c="white")
    fdots = axes[1].scatter([], [], s=10, c="white", zorder=3)
    lines = [axes[1].plot([], [], "-", color="#bbbbbb", lw=1.5)[0] for _ in SKELETON]
    clock = fig.text(0.5, 0.03, "", ha="center", fontsize=8)

    def draw(k):
        i = idx[k]
        o = ro[i][np.all(np.isfinite(ro[i]), 1)]
        dots.set_offsets(o if len(o) else np.empty((0, 2)))
        p = rp[i]
        fdots.set_offsets(
            p[np.all(np.isfinite(p), 1)] if np.isfinite(p).any() else np.empty((0, 2))
        )
        for ln, (a, b) in zip(lines, SKELETON, strict=True):
            pa, pb = joint_xy(p, a), joint_xy(p, b)
            ln.set_data([pa[0], pb[0]], [pa[1], pb[1]])
        clock.set_text(f"t = {times[i]:.2f} s")
        return [dots, fdots, clock, *lines]

    with atomic_path(out) as tmp:
        if suffix == ".gif":
            anim = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
            anim.save(str(tmp), writer=animation.PillowWriter(fps=float(rate)), dpi=dpi)
        elif animation.writers.is_available("ffmpeg"):
            anim = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
            anim.save(str(tmp), writer=animation.FFMpegWriter(fps=float(rate)), dpi=dpi)
        else:
            _write_mp4_cv2(fig, draw, len(idx), tmp, float(rate))
    return out


def _write_mp4_cv2(fig, draw, n: int, path: Path, fps: float) -> None:
    import cv2
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    w, h = canvas.get_width_height()
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not vw.isOpened():
        raise GaitfitError(f"{path}: OpenCV cannot write MP4 here; write a .gif instead")
    try:
        for k in range(n):
            draw(k)
            canvas.draw()
            rgba = np.asarray(canvas.buffer_rgba())
            vw.write(cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGR))
    finally:
        vw.release()
