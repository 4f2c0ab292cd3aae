"""The thesis's figures, drawn from the model: Table 1 / Figure 6 excursion ellipses,
Figure 1 shoulder and hip movement, Figure 3 centre of moment, the Table 4 patterns.

Torso units, phase in cycles (0 = right foot forward double support).
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Sequence

import numpy as np

from ..core.trajectory import JOINT_INDEX
from .common import (
    HIP_COLOUR,
    SHOULDER_COLOUR,
    as_params,
    draw_figure,
    joint_xy,
    label_of,
    new_axes,
)

__all__ = [
    "plot_excursion_ellipses",
    "plot_shoulder_hip_movement",
    "plot_center_of_moment",
    "plot_patterns",
]

_J = JOINT_INDEX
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

    ax = new_axes(ax, (6.0, 4.0))
    items = [params] if isinstance(params, str) or not isinstance(params, Sequence) else params
    th = np.linspace(0, 2 * np.pi, 200)
    for i, p in enumerate(items):
        wp = as_params(p)
        x0 = 1.4 * i
        _, b = _cycle_joints(wp)
        ax.plot([x0], [0.0], "k+", ms=10)
        ax.annotate("Cm", (x0, 0.0), xytext=(6, -12), textcoords="offset points", fontsize=8)
        ex = table1_excursions(float(wp.step), float(wp.torsion_ratio))
        for part, col in (("shoulder", SHOULDER_COLOUR), ("hip", HIP_COLOUR)):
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
        ax.text(x0, 0.75, label_of(p, i), ha="center", fontsize=9)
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

    ax = new_axes(ax, (6.5, 3.5))
    wp = as_params(params)
    phi = np.linspace(0.0, 1.0, 201)
    ang = {k: np.asarray(v) for k, v in rotation_angles(wp, phi).items()}
    for part, col in (("shoulder", SHOULDER_COLOUR), ("hip", HIP_COLOUR)):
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

    ax = new_axes(ax, (6.0, 4.5))
    items = [params] if isinstance(params, str) or not isinstance(params, Sequence) else params
    for i, p in enumerate(items):
        wp = as_params(p)
        still = wp.replace(shoulder_rotation_deg=(0.0, 0.0, 0.0), hip_rotation_deg=(0.0, 0.0, 0.0))
        _, b = _cycle_joints(still)
        front = np.stack([-b[..., 2], b[..., 1]], -1)  # seen from the front: right on the left
        x0 = 1.6 * i
        q = front[0] + [x0, 0.0]
        rs, ls, rh, lh = (q[_J[n]] for n in ("r_shoulder", "l_shoulder", "r_hip", "l_hip"))
        ax.plot([rs[0], ls[0]], [rs[1], ls[1]], "-", color=SHOULDER_COLOUR, lw=3)
        ax.plot([rh[0], lh[0]], [rh[1], lh[1]], "-", color=HIP_COLOUR, lw=3)
        ax.plot([rs[0], rh[0]], [rs[1], rh[1]], "-", color="0.5", lw=1)
        ax.plot([ls[0], lh[0]], [ls[1], lh[1]], "-", color="0.5", lw=1)
        ax.plot([rs[0], lh[0]], [rs[1], lh[1]], ":", color="k", lw=0.8)
        ax.plot([ls[0], rh[0]], [ls[1], rh[1]], ":", color="k", lw=0.8)
        for a, c in (("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"), ("l_shoulder", "l_elbow"),
                     ("l_elbow", "l_wrist"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"),
                     ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("head", "neck")):  # fmt: skip
            pa, pc = joint_xy(q, a), joint_xy(q, c)
            ax.plot([pa[0], pc[0]], [pa[1], pc[1]], "-", color="0.75", lw=1)
        cm = float(cm_from_trajectory(b[:1]))
        ms = 0.5 * (rs + ls)
        mh = 0.5 * (rh + lh)
        cm_pt = ms + cm * (mh - ms)
        cg = front.reshape(-1, 2).mean(0) + [x0, 0.0]
        ax.plot(*cm_pt, "o", color="k", ms=7, label="center of moment" if i == 0 else None)
        ax.plot(*cg, "x", color="#2ca02c", ms=8, mew=2,
                label="centroid of the 13 points (centre of gravity stand-in)" if i == 0 else None)  # fmt: skip
        txt = f"{label_of(p, i)}\nCm = {100 * cm:.1f} % of torso (body widths)"
        ax.text(x0, q[:, 1].min() - 0.2, txt, ha="center", va="top", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), frameon=False)
    ax.set_axis_off()
    ax.set_title("centers of moment and gravity (front view; thesis model: body widths)",
                 fontsize=10)  # fmt: skip
    return ax


def plot_patterns(names: Sequence[str] | None = None, *, gain: float = 3.0, ax=None):
    """The nine Table 4 patterns side by side (3 x 3): each walker from the front at
    right-foot-forward double support (form: shoulder and hip widths, Cm), and below it
    the shoulder (blue) and hip (red) lines seen from above at that moment of maximum yaw,
    the yaw magnified ``gain`` times (motion: torsion ratio)."""
    from ..model.patterns import PATTERN_DESCRIPTIONS, PATTERNS, pattern
    from ..model.walker import rotation_angles

    names = list(PATTERNS if names is None else names)
    ax = new_axes(ax, (9.0, 9.5))
    ncol = 3
    for i, name in enumerate(names):
        wp = pattern(name)
        _, b = _cycle_joints(wp)
        q = np.stack([-b[0, :, 2], b[0, :, 1]], -1)
        x0, y0 = 3.2 * (i % ncol), -5.3 * (i // ncol)
        q = q + [x0, y0]
        draw_figure(ax, q, size=10, lw=1.0)
        rs, ls, rh, lh = (q[_J[n]] for n in ("r_shoulder", "l_shoulder", "r_hip", "l_hip"))
        ax.plot([rs[0], lh[0]], [rs[1], lh[1]], ":", color="k", lw=0.6)
        ax.plot([ls[0], rh[0]], [ls[1], rh[1]], ":", color="k", lw=0.6)
        cm = float(wp.cm)
        ms, mh = 0.5 * (rs + ls), 0.5 * (rh + lh)
        ax.plot(*(ms + cm * (mh - ms)), "ko", ms=4)
        ang = rotation_angles(wp, 0.0)
        yc = y0 - 2.25
        for part, col, w in (
            ("shoulder", SHOULDER_COLOUR, float(wp.shoulder_width)),
            ("hip", HIP_COLOUR, float(wp.hip_width)),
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
    ax.set_title(
        f"Table 4 patterns: front view (Cm from body widths), and shoulder/hip lines from "
        f"above (yaw x{gain:g})"
    )
    return ax
