"""Plots of walkers, fits and indices (matplotlib; safe under the Agg backend).

Every ``plot_*`` function takes ``ax=None`` (a new figure is made through pyplot, so it
shows in a notebook) and returns the Axes it drew on; none calls ``show``.  Views: a 3D
trajectory is drawn from the walker's right side (azimuth 0, DESIGN.md "Views": forward
to the right, up up), whatever its orientation (up and forward are found from the data);
a 2D image trajectory is drawn as the camera saw it (image y down is flipped to up).

- :func:`plot_trajectory`: joint paths and the point-light figure.
- :func:`plot_fit`, :func:`plot_residuals`: a :class:`~gaitfit.fit.FitResult` against data.
- :func:`plot_scales`: a walker's place on the motion scale (torsion ratio, log axis,
  1:4 / 1:1 / 4:1) and the form scale (Cm, 49 % / 52 %), from result JSON.
- :func:`plot_excursion_ellipses` (Table 1 / Figure 6), :func:`plot_shoulder_hip_movement`
  (Figure 1), :func:`plot_center_of_moment` (Figure 3), :func:`plot_patterns` (Table 4).
- :func:`animate_fit`: data and fitted figure side by side as GIF or MP4.
- :func:`save_result_plot`: the one-figure summary written by ``gaitfit analyze --plot``.
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError
from ..io.atomic import atomic_path

__all__ = [
    "SKELETON",
    "side_view",
    "plot_trajectory",
    "plot_fit",
    "plot_residuals",
    "plot_excursion_ellipses",
    "plot_shoulder_hip_movement",
    "plot_center_of_moment",
    "plot_scales",
    "plot_patterns",
    "animate_fit",
    "result_figure",
    "save_result_plot",
]

#: Segments drawn between joints; ``"neck"`` is the shoulder midpoint.
SKELETON: tuple[tuple[str, str], ...] = (
    ("head", "neck"),
    ("r_shoulder", "l_shoulder"),
    ("r_hip", "l_hip"),
    ("r_shoulder", "r_hip"),
    ("l_shoulder", "l_hip"),
    ("r_shoulder", "r_elbow"),
    ("r_elbow", "r_wrist"),
    ("l_shoulder", "l_elbow"),
    ("l_elbow", "l_wrist"),
    ("r_hip", "r_knee"),
    ("r_knee", "r_ankle"),
    ("l_hip", "l_knee"),
    ("l_knee", "l_ankle"),
)

_J = JOINT_INDEX
_RIGHT, _LEFT, _MID = "#d62728", "#1f77b4", "#444444"
_SHOULDER_C, _HIP_C = "#1f77b4", "#d62728"
_MOTION_MARKS = ((0.25, "1:4"), (1.0, "1:1"), (4.0, "4:1"))
_FORM_MARKS = ((0.49, "49 %"), (0.52, "52 %"))


# ---------------------------------------------------------------------------------------
# helpers
class _quiet:
    """Silence numpy's 'mean of empty slice' warnings."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)


def _axes(ax, figsize=(6.0, 4.0)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize)
    return ax


def _joint_colour(name: str) -> str:
    return _RIGHT if name.startswith("r_") else _LEFT if name.startswith("l_") else _MID


def _as_params(p):
    from ..core.params import WalkerParams
    from ..model.patterns import pattern

    if isinstance(p, WalkerParams):
        return p
    if isinstance(p, str):
        return pattern(p)
    raise GaitfitError(f"expected a WalkerParams or a pattern name, got {type(p).__name__}")


def _label_of(p, i: int) -> str:
    return p if isinstance(p, str) else f"walker {i + 1}"


def _side_basis(p: np.ndarray) -> np.ndarray:
    """``(3, 2)`` matrix whose columns are the forward and up unit vectors of 3D data.

    Up: the mean ankles -> head direction made orthogonal to the walking direction (the
    mean hip velocity), snapped to a coordinate axis within 5 deg.  Forward: the hip
    velocity; on a treadmill, the main horizontal direction of the ankles' swing.
    """
    with _quiet():
        pel = 0.5 * (p[:, _J["r_hip"]] + p[:, _J["l_hip"]])
        if not np.any(np.isfinite(pel)):
            pel = np.nanmean(p, axis=1)
        v = np.nanmean(np.diff(pel, axis=0), axis=0)
        d = np.nanmean(p[:, _J["head"]] - 0.5 * (p[:, _J["r_ankle"]] + p[:, _J["l_ankle"]]), 0)
        if not np.all(np.isfinite(d)):
            d = np.nanmean(p[:, _J["head"]] - pel, axis=0)
    if not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
        from ..indices import up_vector

        d = up_vector(p)
    v = v if np.all(np.isfinite(v)) else np.zeros(3)
    travel = np.linalg.norm(v) * max(p.shape[0] - 1, 1)
    swing = p[:, _J["r_ankle"]] - p[:, _J["l_ankle"]]
    swing = swing[np.all(np.isfinite(swing), axis=1)]
    spread = float(np.sqrt(np.mean(np.sum(swing**2, 1)))) if swing.size else 0.0
    walking = travel >= 0.5 * spread and travel > 0
    up = d / np.linalg.norm(d)
    if walking:
        vh = v / np.linalg.norm(v)
        up = up - (up @ vh) * vh
        up /= np.linalg.norm(up)
    k = int(np.argmax(np.abs(up)))
    if abs(up[k]) > math.cos(math.radians(5.0)):
        up = np.sign(up[k]) * np.eye(3)[k]
    if walking:
        v = v - (v @ up) * up
    elif swing.shape[0] > 2:  # treadmill: forward = the ankles' swing axis
        swing = swing - np.outer(swing @ up, up)
        _, _, vt = np.linalg.svd(swing - swing.mean(0), full_matrices=False)
        v = vt[0]
        with _quiet():
            head_fwd = np.nanmean(p[:, _J["head"]] - pel, axis=0)  # the head leans forward
        if np.all(np.isfinite(head_fwd)) and v @ head_fwd < 0:
            v = -v
    if np.linalg.norm(v) < 1e-12:
        v = np.eye(3)[(k + 1) % 3]
    return np.stack([v / np.linalg.norm(v), up], axis=1)


def side_view(traj: Trajectory) -> np.ndarray:
    """``(frames, 13, 2)`` positions as seen from the walker's right (forward, up).

    3D data: up is the coordinate axis nearest to ankles -> head, forward the mean hip
    velocity (on a treadmill, the main horizontal direction of the ankles' swing).
    2D image data: ``(x, -y)``.  Units are those of the data.
    """
    traj = traj.canonical()
    p = np.asarray(traj.positions, float)
    if traj.dim == 2:
        return p * [1.0, -1.0 if traj.coords == "image" else 1.0]
    return p @ _side_basis(p)


def _joint_xy(q: np.ndarray, name: str) -> np.ndarray:
    if name == "neck":
        return 0.5 * (q[..., _J["r_shoulder"], :] + q[..., _J["l_shoulder"], :])
    return q[..., _J[name], :]


def _draw_figure(ax, q: np.ndarray, *, dots=True, sticks=True, colour=None, size=18, lw=1.5):
    """Draw one frame ``q`` (13, 2) as dots and sticks; returns the artists."""
    arts = []
    if sticks:
        for a, b in SKELETON:
            pa, pb = _joint_xy(q, a), _joint_xy(q, b)
            c = colour or (_joint_colour(b) if b != "neck" else _MID)
            (ln,) = ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "-", color=c, lw=lw)
            arts.append(ln)
    if dots:
        arts.append(
            ax.scatter(
                q[:, 0], q[:, 1], s=size, c=colour or [_joint_colour(j) for j in JOINTS], zorder=3
            )
        )
    return arts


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
    B = _side_basis(obs)
    return obs @ B, pred @ B


def _entry(d, key):
    e = d.get(key) if isinstance(d, dict) else None
    if not isinstance(e, dict):
        return None, None
    return e.get("value"), e.get("stderr")


# ---------------------------------------------------------------------------------------
# trajectories and fits
def plot_trajectory(
    traj: Trajectory,
    *,
    joints: Sequence[str] | None = None,
    figure_at: Sequence[int] | int | None = 0,
    relative: bool = False,
    ax=None,
):
    """Joint paths (side view) with the point-light figure at the frames ``figure_at``.

    ``relative=True`` subtracts the hip midpoint of each frame, so the paths become the
    orbits about the body; ``joints`` limits the paths drawn (default: all 13).
    """
    ax = _axes(ax, (7.0, 3.5))
    q = side_view(traj)
    if relative:
        pel = 0.5 * (q[:, _J["r_hip"]] + q[:, _J["l_hip"]])
        q = q - pel[:, None, :]
    names = list(joints) if joints is not None else list(JOINTS)
    for name in names:
        if name not in _J:
            raise GaitfitError(f"unknown joint {name!r}; use one of {', '.join(JOINTS)}")
        pj = q[:, _J[name]]
        ax.plot(pj[:, 0], pj[:, 1], "-", lw=0.8, color=_joint_colour(name), alpha=0.6)
    if figure_at is not None:
        frames = [figure_at] if np.ndim(figure_at) == 0 else list(figure_at)
        for f in frames:
            _draw_figure(ax, q[int(f)], size=14, lw=1.0)
    ax.set_aspect("equal", adjustable="datalim")
    u = traj.units
    ax.set_xlabel(f"forward ({u})" if traj.dim == 3 else f"image x ({u})")
    ax.set_ylabel(f"up ({u})" if traj.dim == 3 else f"image -y ({u})")
    ax.set_title("joint paths" + (" relative to the hips" if relative else ""))
    return ax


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
    ax = _axes(ax, (7.0, 6.0))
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
        col = _joint_colour(name)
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
    ax = _axes(ax, (6.0, 3.0))
    obs, pred, times = _aligned(data_traj, fit_result)
    err2 = np.sum((pred - obs) ** 2, axis=-1)  # NaN where either is missing
    units = getattr(fit_result, "units", data_traj.units)
    with np.errstate(invalid="ignore"), _quiet():
        if kind == "joint":
            rms = np.sqrt(np.nanmean(err2, axis=0))
            ax.bar(np.arange(13), np.nan_to_num(rms), color=[_joint_colour(j) for j in JOINTS])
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


# ---------------------------------------------------------------------------------------
# the thesis's figures
_N_PHASE = 181


def _cycle_joints(params) -> tuple[np.ndarray, np.ndarray]:
    """Phases ``linspace(0, 1, 181)`` and the 13 joints relative to Cm at each."""
    phi = np.linspace(0.0, 1.0, _N_PHASE)
    return phi, np.asarray(_body_cycle()(params, phi))


@functools.cache
def _body_cycle():
    import equinox as eqx
    import jax

    from ..model.walker import body_joints

    return eqx.filter_jit(lambda p, phi: jax.vmap(lambda f: body_joints(p, f))(phi))


def plot_excursion_ellipses(
    params=("table2-male", "table2-female"),
    *,
    magnify: float = 5.0,
    table1: bool = True,
    ax=None,
):
    """Table 1 / Figure 6: the right shoulder's and right hip's paths relative to the body
    centre (Cm) over one cycle, side view (forward right, up up).

    The paths are magnified ``magnify`` times about their mean positions (the
    excursions are a few percent of the step); arrows show the direction of travel
    (counter-clockwise seen from the walker's right, as in the thesis).  Dashed: the
    ellipse with Table 1's x- and y-excursions as half-axes for the walker's torsion
    ratio and step (:func:`gaitfit.indices.table1_excursions`).  ``params``: a
    :class:`~gaitfit.params.WalkerParams`, a pattern name, or a sequence of them, drawn
    side by side.
    """
    from ..indices import table1_excursions

    ax = _axes(ax, (6.0, 4.0))
    items = [params] if isinstance(params, str) or not isinstance(params, Sequence) else params
    th = np.linspace(0, 2 * np.pi, 200)
    for i, p in enumerate(items):
        wp = _as_params(p)
        x0 = 1.4 * i
        _, b = _cycle_joints(wp)
        ax.plot([x0], [0.0], "k+", ms=10)
        ax.annotate("Cm", (x0, 0.0), xytext=(6, -12), textcoords="offset points", fontsize=8)
        ex = table1_excursions(float(wp.step), float(wp.torsion_ratio))
        for part, col in (("shoulder", _SHOULDER_C), ("hip", _HIP_C)):
            q = b[:, _J[f"r_{part}"], :2]
            m = q.mean(0)
            d = (q - m) * magnify
            ax.plot(x0 + m[0] + d[:, 0], m[1] + d[:, 1], "-", color=col, lw=1.6)
            for k in (len(d) // 8, 5 * len(d) // 8):
                ax.annotate(
                    "",
                    xy=(x0 + m[0] + d[k + 1, 0], m[1] + d[k + 1, 1]),
                    xytext=(x0 + m[0] + d[k - 1, 0], m[1] + d[k - 1, 1]),
                    arrowprops=dict(arrowstyle="-|>", color=col, lw=1.2),
                )
            if table1:
                ax.plot(
                    x0 + m[0] + magnify * ex[part]["x"] * np.cos(th),
                    m[1] + magnify * ex[part]["y"] * np.sin(th),
                    "--",
                    color=col,
                    lw=0.8,
                    alpha=0.8,
                )
            ax.plot([x0, x0 + m[0]], [0.0, m[1]], ":", color="0.6", lw=0.8)
            ax.annotate(
                f"R {part}", (x0 + m[0], m[1]), xytext=(10, 4), textcoords="offset points",
                fontsize=8, color=col,
            )  # fmt: skip
        ax.text(x0, 0.75, _label_of(p, i), ha="center", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("forward (torso units)")
    ax.set_ylabel("up (torso units)")
    ax.set_title(
        f"shoulder and hip excursions relative to Cm (x{magnify:g}); dashed: Table 1",
        fontsize=10,
    )
    return ax


def plot_shoulder_hip_movement(params="table2-male", *, ax=None):
    """Figure 1: shoulder and hip roll (x, solid) and yaw (y, dashed) over one cycle.

    Positive roll is the right side up, positive yaw the right side forward; the support
    phases of "The Walk Cycle" are marked (right single support at 1/4: right hip up,
    right shoulder down).
    """
    from ..model.walker import rotation_angles

    ax = _axes(ax, (6.5, 3.5))
    wp = _as_params(params)
    phi = np.linspace(0.0, 1.0, 201)
    ang = {k: np.asarray(v) for k, v in rotation_angles(wp, phi).items()}
    for part, col in (("shoulder", _SHOULDER_C), ("hip", _HIP_C)):
        ax.plot(phi, ang[part][0], "-", color=col, label=f"{part} roll (x): right side up")
        ax.plot(phi, ang[part][1], "--", color=col, label=f"{part} yaw (y): right side forward")
    ax.axhline(0.0, color="0.7", lw=0.6)
    marks = (
        (0.0, "R foot fwd\ndouble support"),
        (0.25, "R single\nsupport"),
        (0.5, "L foot fwd\ndouble support"),
        (0.75, "L single\nsupport"),
    )
    for x, lab in marks:
        ax.axvline(x, color="0.85", lw=0.8, zorder=0)
        ax.text(x + 0.005, 0.98, lab, transform=ax.get_xaxis_transform(), va="top", fontsize=7)
    ax.set_xlim(0, 1)
    ax.set_xlabel("gait phase (cycles)")
    ax.set_ylabel("rotation (deg)")
    ax.legend(fontsize=7, loc="lower left", frameon=False, ncol=2)
    ax.set_title("shoulder and hip movement during the walk cycle", fontsize=10)
    return ax


def plot_center_of_moment(params=("1.10-4.00", "0.98-0.25"), *, ax=None):
    """Figure 3: front view of the torso with the diagonals whose crossing is Cm (Formula 1)
    and, as a stand-in for the centre of gravity, the cycle-mean centroid of the 13 points
    (the thesis gives no number for the centre of gravity)."""
    from ..indices import cm_from_trajectory

    ax = _axes(ax, (6.0, 4.5))
    items = [params] if isinstance(params, str) or not isinstance(params, Sequence) else params
    for i, p in enumerate(items):
        wp = _as_params(p)
        still = wp.replace(shoulder_rotation_deg=(0.0, 0.0, 0.0), hip_rotation_deg=(0.0, 0.0, 0.0))
        _, b = _cycle_joints(still)
        front = np.stack([-b[..., 2], b[..., 1]], -1)  # seen from the front: right on the left
        x0 = 1.6 * i
        q = front[0] + [x0, 0.0]
        rs, ls, rh, lh = (q[_J[n]] for n in ("r_shoulder", "l_shoulder", "r_hip", "l_hip"))
        ax.plot([rs[0], ls[0]], [rs[1], ls[1]], "-", color=_SHOULDER_C, lw=3)
        ax.plot([rh[0], lh[0]], [rh[1], lh[1]], "-", color=_HIP_C, lw=3)
        ax.plot([rs[0], rh[0]], [rs[1], rh[1]], "-", color="0.5", lw=1)
        ax.plot([ls[0], lh[0]], [ls[1], lh[1]], "-", color="0.5", lw=1)
        ax.plot([rs[0], lh[0]], [rs[1], lh[1]], ":", color="k", lw=0.8)
        ax.plot([ls[0], rh[0]], [ls[1], rh[1]], ":", color="k", lw=0.8)
        for a, c in (("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"), ("l_shoulder", "l_elbow"),
                     ("l_elbow", "l_wrist"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"),
                     ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("head", "neck")):  # fmt: skip
            pa, pc = _joint_xy(q, a), _joint_xy(q, c)
            ax.plot([pa[0], pc[0]], [pa[1], pc[1]], "-", color="0.75", lw=1)
        cm = float(cm_from_trajectory(b[:1]))
        ms = 0.5 * (rs + ls)
        mh = 0.5 * (rh + lh)
        cm_pt = ms + cm * (mh - ms)
        cg = front.reshape(-1, 2).mean(0) + [x0, 0.0]
        ax.plot(*cm_pt, "o", color="k", ms=7, label="center of moment" if i == 0 else None)
        ax.plot(*cg, "x", color="#2ca02c", ms=8, mew=2,
                label="centroid of the 13 points (centre of gravity stand-in)" if i == 0 else None)  # fmt: skip
        ax.text(x0, q[:, 1].min() - 0.2, f"{_label_of(p, i)}\nCm = {100 * cm:.1f} % of torso",
                ha="center", va="top", fontsize=9)  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), frameon=False)
    ax.set_axis_off()
    ax.set_title("centers of moment and gravity (front view)", fontsize=10)
    return ax


def plot_patterns(names: Sequence[str] | None = None, *, gain: float = 3.0, ax=None):
    """The nine Table 4 patterns side by side (3 x 3): each walker from the front at
    right-foot-forward double support (form: shoulder and hip widths, Cm), and below it
    the shoulder (blue) and hip (red) lines seen from above at that moment of maximum yaw,
    the yaw magnified ``gain`` times (motion: torsion ratio)."""
    from ..model.patterns import PATTERN_DESCRIPTIONS, PATTERNS, pattern
    from ..model.walker import rotation_angles

    names = list(PATTERNS if names is None else names)
    ax = _axes(ax, (9.0, 9.5))
    ncol = 3
    for i, name in enumerate(names):
        wp = pattern(name)
        _, b = _cycle_joints(wp)
        q = np.stack([-b[0, :, 2], b[0, :, 1]], -1)
        x0, y0 = 3.2 * (i % ncol), -5.3 * (i // ncol)
        q = q + [x0, y0]
        _draw_figure(ax, q, size=10, lw=1.0)
        rs, ls, rh, lh = (q[_J[n]] for n in ("r_shoulder", "l_shoulder", "r_hip", "l_hip"))
        ax.plot([rs[0], lh[0]], [rs[1], lh[1]], ":", color="k", lw=0.6)
        ax.plot([ls[0], rh[0]], [ls[1], rh[1]], ":", color="k", lw=0.6)
        cm = float(wp.cm)
        ms, mh = 0.5 * (rs + ls), 0.5 * (rh + lh)
        ax.plot(*(ms + cm * (mh - ms)), "ko", ms=4)
        ang = rotation_angles(wp, 0.0)
        yc = y0 - 2.25
        for part, col, w in (
            ("shoulder", _SHOULDER_C, float(wp.shoulder_width)),
            ("hip", _HIP_C, float(wp.hip_width)),
        ):
            yaw = math.radians(gain * float(ang[part][1]))
            # seen from above, forward up the page, walker's right on the left (as in front)
            dx, dy = -0.5 * w * math.cos(yaw), 0.5 * w * math.sin(yaw)
            ax.plot([x0 + dx, x0 - dx], [yc + dy, yc - dy], "-", color=col, lw=2.5)
        ax.text(
            x0, y0 - 2.75,
            f"{name}\n{textwrap.fill(PATTERN_DESCRIPTIONS.get(name, ''), 24)}\n"
            f"Cm {100 * cm:.1f} %, torsion {float(wp.torsion_ratio):.2f}",
            ha="center", va="top", fontsize=8,
        )  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_axis_off()
    ax.set_title(f"Table 4 patterns: front view, and shoulder/hip lines from above (yaw x{gain:g})")
    return ax


# ---------------------------------------------------------------------------------------
# the two scales
def _motion_u(r, lo, hi):
    return (math.log(r) - math.log(lo)) / (math.log(hi) - math.log(lo))


def plot_scales(results, *, labels: Sequence[str] | None = None, truth=None, ax=None):
    """The walkers' place on the two scales, from result JSON (one dict or a list).

    Top, motion: torsion ratio (shoulder yaw / hip yaw) on a log axis with the 1:4
    (feminine), 1:1 and 4:1 (masculine) marks.  Bottom, form: center of moment Cm with
    the 49 % (female) and 52 % (male) marks.  Error bars are +-1 stderr; a null value is
    written 'not identifiable'.  ``truth``: optional ``{"cm": ..., "torsion_ratio": ...}``
    (or a list, one per result) drawn as open markers.
    """
    import matplotlib.colors as mcolors

    ax = _axes(ax, (7.0, 2.8))
    res = [results] if isinstance(results, dict) else list(results)
    truths = [truth] * len(res) if isinstance(truth, dict) or truth is None else list(truth)
    cols = list(mcolors.TABLEAU_COLORS.values())
    # ranges: at least the marks, widened to hold the values (within limits)
    r_lo, r_hi, c_lo, c_hi = 1 / 8, 8.0, 0.44, 0.58
    pts = []
    for i, r in enumerate(res):
        t = truths[i] if i < len(truths) else None
        pts.append((_entry(r, "torsion_ratio"), _entry(r, "cm")))
        if t:
            pts.append(((t.get("torsion_ratio"), None), (t.get("cm"), None)))
    for (tv, _), (cv, cs) in pts:
        if tv is not None and np.isfinite(tv) and tv > 0:
            r_lo = max(min(r_lo, tv / 1.5), 1 / 64)
            r_hi = min(max(r_hi, tv * 1.5), 64.0)
        if cv is not None and np.isfinite(cv):
            c_lo = max(min(c_lo, cv - (cs or 0) - 0.01), 0.2)
            c_hi = min(max(c_hi, cv + (cs or 0) + 0.01), 0.8)
    y_m, y_f = 1.0, 0.0

    def mu(v):
        return _motion_u(min(max(v, r_lo), r_hi), r_lo, r_hi)

    def fu(v):
        return (min(max(v, c_lo), c_hi) - c_lo) / (c_hi - c_lo)

    for y in (y_m, y_f):
        ax.plot([0, 1], [y, y], "-", color="k", lw=1.2)
    # motion ticks
    for e in range(int(math.floor(math.log2(r_lo))), int(math.ceil(math.log2(r_hi))) + 1):
        v = 2.0**e
        if r_lo <= v <= r_hi:
            ax.plot([mu(v)] * 2, [y_m - 0.04, y_m + 0.04], "-", color="0.5", lw=0.8)
    for v, lab in _MOTION_MARKS:
        ax.plot([mu(v)] * 2, [y_m - 0.1, y_m + 0.1], "-", color="k", lw=1.5)
        ax.text(mu(v), y_m - 0.14, lab, ha="center", va="top", fontsize=9)
    ax.text(0.0, y_m + 0.3, "motion: torsion ratio (shoulder yaw / hip yaw, log)", fontsize=9)
    ax.text(0.0, y_m - 0.3, "feminine", fontsize=7, color="0.4", va="top")
    ax.text(1.0, y_m - 0.3, "masculine", fontsize=7, color="0.4", ha="right", va="top")
    # form ticks
    for v in np.arange(math.ceil(c_lo * 100), math.floor(c_hi * 100) + 1) / 100:
        ax.plot([fu(v)] * 2, [y_f - 0.04, y_f + 0.04], "-", color="0.5", lw=0.8)
    for v, lab in _FORM_MARKS:
        ax.plot([fu(v)] * 2, [y_f - 0.1, y_f + 0.1], "-", color="k", lw=1.5)
        ax.text(fu(v), y_f - 0.14, lab, ha="center", va="top", fontsize=9)
    ax.text(0.0, y_f + 0.3, "form: center of moment Cm (fraction of torso from shoulders)",
            fontsize=9)  # fmt: skip
    ax.text(0.0, y_f - 0.3, f"{100 * c_lo:.0f} %", fontsize=7, color="0.4", va="top")
    ax.text(1.0, y_f - 0.3, f"{100 * c_hi:.0f} %", fontsize=7, color="0.4", ha="right", va="top")
    # walkers
    n = max(len(res), 1)
    for i, r in enumerate(res):
        col = cols[i % len(cols)]
        lab = (labels[i] if labels is not None and i < len(labels) else None) or (
            Path(str(r.get("input"))).name if r.get("input") else f"walker {i + 1}"
        )
        dy = 0.12 * (i - (n - 1) / 2) / max(n - 1, 1) if n > 1 else 0.0
        if r.get("error"):
            continue  # failed inputs are listed by the caller
        for y, key, f, lo, hi in ((y_m, "torsion_ratio", mu, r_lo, r_hi),
                                  (y_f, "cm", fu, c_lo, c_hi)):  # fmt: skip
            v, s = _entry(r, key)
            if v is None or not np.isfinite(v) or (key == "torsion_ratio" and v <= 0):
                ax.text(0.5, y + 0.12 + dy, f"{lab}: not identifiable", color=col,
                        ha="center", fontsize=8, style="italic")  # fmt: skip
                continue
            u = f(v)
            if s is not None and np.isfinite(s) and s > 0:
                a = f(max(v - s, lo * (1 + 1e-9)) if key == "torsion_ratio" else v - s)
                ax.plot([a, f(v + s)], [y + dy] * 2, "-", color=col, lw=2.5, alpha=0.6)
                ax.plot([a, f(v + s)], [y + dy] * 2, "|", color=col, ms=8)
            out = not (lo <= v <= hi)
            ax.plot([u], [y + dy], ">" if v > hi else "<" if out else "o", color=col, ms=8,
                    label=lab if key == "cm" else None)  # fmt: skip
        t = truths[i] if i < len(truths) else None
        if t:
            if t.get("torsion_ratio"):
                ax.plot([mu(t["torsion_ratio"])], [y_m + dy], "o", mfc="none", mec=col, ms=12)
            if t.get("cm") is not None:
                ax.plot([fu(t["cm"])], [y_f + dy], "o", mfc="none", mec=col, ms=12)
    if len(res) <= 8 and any(not r.get("error") for r in res):
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.55, 1.55)
    ax.set_axis_off()
    return ax


# ---------------------------------------------------------------------------------------
# animation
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
    with _quiet():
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
            pa, pb = _joint_xy(p, a), _joint_xy(p, b)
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


# ---------------------------------------------------------------------------------------
# summary figure
def _fmt(e, digits=3) -> str:
    if not isinstance(e, dict) or e.get("value") is None:
        return "not identifiable"
    s = e.get("stderr")
    return f"{e['value']:.{digits}f}" + ("" if s is None else f" ± {s:.{digits}f}")


def _plot_rotations(ax, res: list[dict]):
    ok = [(i, r) for i, r in enumerate(res) if not r.get("error")]
    labels = [f"{p} {a}" for p in ("shoulder", "hip") for a in "xyz"]
    width = 0.8 / max(len(ok), 1)
    cols = __import__("matplotlib.colors", fromlist=["x"]).TABLEAU_COLORS
    cols = list(cols.values())
    for j, (i, r) in enumerate(ok):
        vals, errs = [], []
        for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
            for a in "xyz":
                v, s = _entry(r.get(part, {}), a)
                vals.append(np.nan if v is None else v)
                errs.append(0.0 if s is None else s)
        x = np.arange(6) + (j - (len(ok) - 1) / 2) * width
        ax.bar(x, np.nan_to_num(vals), width, yerr=errs, color=cols[i % len(cols)], capsize=2)
        for xx, v in zip(x, vals, strict=True):
            if not np.isfinite(v):
                ax.text(xx, 0, "n/i", ha="center", va="bottom", fontsize=6, rotation=90)
    ax.set_xticks(np.arange(6), labels, fontsize=8)
    ax.set_ylabel("amplitude (deg)")
    ax.set_title("rotation amplitudes (±1 stderr; n/i = not identifiable)", fontsize=9)
    return ax


def result_figure(results):
    """A :class:`matplotlib.figure.Figure` summarising result JSON: the two scales, the
    rotation amplitudes and a table of the indices (no pyplot state is touched)."""
    from matplotlib.figure import Figure

    res = [results] if isinstance(results, dict) else list(results)
    fig = Figure(figsize=(8.5, 7.0), dpi=100)
    gs = fig.add_gridspec(3, 1, height_ratios=[1.1, 1.0, 0.7], hspace=0.4)
    plot_scales(res, ax=fig.add_subplot(gs[0]))
    _plot_rotations(fig.add_subplot(gs[1]), res)
    axt = fig.add_subplot(gs[2])
    axt.set_axis_off()
    lines = []
    for r in res[:6]:
        name = Path(str(r.get("input"))).name
        if r.get("error"):
            lines.append(f"{name}: error: {r['error']}"[:110])
            continue
        f = r.get("fit", {})
        lines.append(
            f"{name}: Cm {_fmt(r.get('cm'))}   torsion {_fmt(r.get('torsion_ratio'))}   "
            f"s/h {_fmt(r.get('shoulder_hip_ratio'))}"
        )
        lines.append(
            f"    period {_fmt(r.get('period_s'))} s   Cutting torsion "
            f"{_fmt(r.get('cutting_torsion_deg'), 2)} deg   rms {f.get('rms_residual', float('nan')):.3g} "
            f"{f.get('units', '')}   converged {f.get('converged')}   warnings {len(r.get('warnings', []))}"
        )
    if len(res) > 6:
        lines.append(f"... and {len(res) - 6} more inputs")
    axt.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=7.5)
    fig.suptitle("gaitfit analysis", fontsize=12)
    return fig


def save_result_plot(results, path) -> Path:
    """Write :func:`result_figure` of ``results`` (result JSON, one or a list) to ``path``
    (.png, .svg or .pdf) atomically.  If every input failed, raise their error instead
    (no plot of nothing is written)."""
    path = Path(path)
    res = [results] if isinstance(results, dict) else list(results)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise GaitfitError(f"{path}: a plot is written as .png, .svg or .pdf")
    if not res:
        raise GaitfitError("no results to plot")
    if all(r.get("error") for r in res):
        if len(res) == 1:
            raise GaitfitError(res[0]["error"])
        raise GaitfitError(f"none of the {len(res)} inputs could be analysed; no plot written")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = result_figure(res)
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, bbox_inches="tight")
    return path
