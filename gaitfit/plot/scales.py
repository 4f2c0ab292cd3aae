"""The motion and form scales and the one-figure summary of result JSON.

- :func:`plot_scales`: torsion ratio on a log axis (1:4 / 1:1 / 4:1) and Cm, labelled by
  its widths: body widths against the thesis's 49 % / 52 %, joint centres without them.
- :func:`result_figure`, :func:`save_result_plot`: the summary written by
  ``gaitfit analyze --plot`` (scales, rotation amplitudes, a table of the indices).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import GaitfitError
from ..io.atomic import atomic_path
from ..results import CM_WIDTHS, CM_WIDTHS_WORDS, cm_widths
from .common import entry, new_axes

__all__ = ["plot_scales", "result_cm_widths", "result_figure", "save_result_plot"]

_MOTION_MARKS = ((0.25, "1:4"), (1.0, "1:1"), (4.0, "4:1"))
#: body-width anchors: Cutting, Proffitt & Kozlowski (1978, Table 1) via the thesis
_FORM_MARKS = ((0.49, "49 %"), (0.52, "52 %"))
#: joint-centre Cm of six real walks (CMU 02_01, 35_01, 07_01, 08_02, 16_58, 39_10; sex
#: not labelled), from an independent script (shared/data/external/README.md)
_JOINT_CENTRE_REAL = (0.646, 0.675)
_FORM_TITLE = {
    "body-width": "form: Cm from body widths, fraction of torso from the shoulders "
    "(thesis: 49 % female, 52 % male)",
    "joint-centre": "form: Cm from joint-centre widths (the thesis's 49 %/52 % are body "
    "widths: not comparable, not drawn)",
}
_FORM_RANGE = {"body-width": (0.44, 0.58), "joint-centre": (0.60, 0.72)}


def _motion_u(r, lo, hi):
    return (math.log(r) - math.log(lo)) / (math.log(hi) - math.log(lo))


def result_cm_widths(result) -> str | None:
    """The ``cm_widths`` of a result JSON object (from its Cm value where the key is
    absent, as in results written before it existed)."""
    if "cm_widths" in result:
        return result["cm_widths"]
    return cm_widths(result.get("cm"))


def plot_scales(results, *, labels: Sequence[str] | None = None, truth=None, ax=None):
    """The walkers' place on the two scales, from result JSON (one dict or a list).

    Top, motion: torsion ratio (shoulder yaw / hip yaw) on a log axis with the 1:4
    (feminine), 1:1 and 4:1 (masculine) marks.  Below, form: center of moment Cm, one row
    per kind of widths (:func:`gaitfit.results.cm_widths`).  A body-width Cm is placed
    against the thesis's 49 % (female) and 52 % (male) marks; a joint-centre Cm (real
    mocap) gets no such marks, only the range of six real walks, since the anchors are
    body widths (docs/conventions.md, "Which Cm").  Error bars are +-1 stderr; a null
    value is written 'not identifiable'.  ``truth``: optional ``{"cm": ...,
    "torsion_ratio": ...}`` (or a list, one per result) drawn as open markers.
    """
    import matplotlib.colors as mcolors

    res = [results] if isinstance(results, dict) else list(results)
    truths = [truth] * len(res) if isinstance(truth, dict) or truth is None else list(truth)
    truths = (truths + [None] * len(res))[: len(res)]
    cols = list(mcolors.TABLEAU_COLORS.values())
    kinds = [None if r.get("error") else result_cm_widths(r) for r in res]
    t_kinds = [cm_widths(t.get("cm")) if t else None for t in truths]
    rows = [k for k in CM_WIDTHS if k in kinds or k in t_kinds] or ["body-width"]
    ax = new_axes(ax, (7.0, 2.8 + 1.2 * (len(rows) - 1)))
    y_m = float(len(rows))
    y_row = {k: float(len(rows) - 1 - i) for i, k in enumerate(rows)}
    # ranges: at least the marks, widened to hold the values (within limits)
    r_lo, r_hi = 1 / 8, 8.0
    c_rng = {k: list(_FORM_RANGE[k]) for k in rows}
    for i, r in enumerate(res):
        t = truths[i]
        pts = [(entry(r, "torsion_ratio"), entry(r, "cm"), kinds[i])]
        if t:
            pts.append(((t.get("torsion_ratio"), None), (t.get("cm"), None), t_kinds[i]))
        for (tv, _), (cv, cs), k in pts:
            if tv is not None and np.isfinite(tv) and tv > 0:
                r_lo = max(min(r_lo, tv / 1.5), 1 / 64)
                r_hi = min(max(r_hi, tv * 1.5), 64.0)
            if cv is not None and np.isfinite(cv) and k in c_rng:
                c_rng[k][0] = max(min(c_rng[k][0], cv - (cs or 0) - 0.01), 0.2)
                c_rng[k][1] = min(max(c_rng[k][1], cv + (cs or 0) + 0.01), 0.8)

    def mu(v):
        return _motion_u(min(max(v, r_lo), r_hi), r_lo, r_hi)

    def form_u(k):
        lo, hi = c_rng[k]
        return lambda v: (min(max(v, lo), hi) - lo) / (hi - lo)

    ax.plot([0, 1], [y_m, y_m], "-", color="k", lw=1.2)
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
    # form rows, one per kind of widths
    for k in rows:
        y, fu, (lo, hi) = y_row[k], form_u(k), c_rng[k]
        ax.plot([0, 1], [y, y], "-", color="k", lw=1.2)
        for v in np.arange(math.ceil(lo * 100), math.floor(hi * 100) + 1) / 100:
            ax.plot([fu(v)] * 2, [y - 0.04, y + 0.04], "-", color="0.5", lw=0.8)
        if k == "body-width":
            for v, lab in _FORM_MARKS:
                ax.plot([fu(v)] * 2, [y - 0.1, y + 0.1], "-", color="k", lw=1.5)
                ax.text(fu(v), y - 0.14, lab, ha="center", va="top", fontsize=9)
        else:
            a, b = (fu(v) for v in _JOINT_CENTRE_REAL)
            ax.fill_between([a, b], y - 0.08, y + 0.08, color="0.85", lw=0)
            ax.text(0.5 * (a + b), y - 0.14, "6 CMU walks (sex not labelled)", ha="center",
                    va="top", fontsize=7, color="0.3")  # fmt: skip
        ax.text(0.0, y + 0.3, _FORM_TITLE[k], fontsize=9)
        ax.text(0.0, y - 0.3, f"{100 * lo:.0f} %", fontsize=7, color="0.4", va="top")
        ax.text(1.0, y - 0.3, f"{100 * hi:.0f} %", fontsize=7, color="0.4", ha="right", va="top")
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
        k = kinds[i] if kinds[i] in y_row else rows[0]
        scales = ((y_m, "torsion_ratio", mu, r_lo, r_hi), (y_row[k], "cm", form_u(k), *c_rng[k]))
        for y, key, f, lo, hi in scales:
            v, s = entry(r, key)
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
        t = truths[i]
        if t:
            if t.get("torsion_ratio"):
                ax.plot([mu(t["torsion_ratio"])], [y_m + dy], "o", mfc="none", mec=col, ms=12)
            if t.get("cm") is not None and t_kinds[i] in y_row:
                fu = form_u(t_kinds[i])
                ax.plot([fu(t["cm"])], [y_row[t_kinds[i]] + dy], "o", mfc="none", mec=col, ms=12)
    if len(res) <= 8 and any(not r.get("error") for r in res):
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.55, y_m + 0.55)
    ax.set_axis_off()
    return ax


def _fmt(e, digits=3) -> str:
    if not isinstance(e, dict) or e.get("value") is None:
        return "not identifiable"
    s = e.get("stderr")
    return f"{e['value']:.{digits}f}" + ("" if s is None else f" ± {s:.{digits}f}")


def _kind_note(r) -> str:
    k = result_cm_widths(r)
    return f" ({CM_WIDTHS_WORDS[k]})" if k in CM_WIDTHS_WORDS else ""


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
                v, s = entry(r.get(part, {}), a)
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
    extra = max(len({result_cm_widths(r) for r in res if not r.get("error")} - {None}) - 1, 0)
    fig = Figure(figsize=(8.5, 7.0 + 0.8 * extra), dpi=100)  # a second form row: taller
    gs = fig.add_gridspec(3, 1, height_ratios=[1.1 + 0.5 * extra, 1.0, 0.7], hspace=0.4)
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
            f"{name}: Cm {_fmt(r.get('cm'))}{_kind_note(r)}   "
            f"torsion {_fmt(r.get('torsion_ratio'))}   "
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
