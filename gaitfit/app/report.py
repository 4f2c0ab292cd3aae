"""One self-contained HTML report of an analysis: plots (embedded PNG) and the indices.

``write_report(input, out_html)`` loads the input (a trajectory file, or a video that is
tracked), fits it once, and writes a single page with no external resources: no
scripts, no stylesheets or images fetched from anywhere (``data:`` URIs only), so it
opens offline and can be mailed as one file.  The numbers in the page are the result
JSON of DESIGN.md, exactly what ``gaitfit analyze INPUT --json -`` prints.  Bad input
raises :class:`~gaitfit.errors.GaitfitError`; the page is written atomically, so a failure
leaves no partial file.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io as _io
import warnings
from pathlib import Path

from ..errors import GaitfitError
from ..io.atomic import atomic_path
from ..results import JOINT_CENTRE_CM, cm_label, cm_widths

__all__ = ["write_report", "report_html"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;
max-width:60em;color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.5em;margin-bottom:0.2em} h2{font-size:1.15em;margin-top:1.6em;
border-bottom:1px solid #ddd} table{border-collapse:collapse;margin:0.5em 0}
td,th{padding:0.2em 0.8em;border-bottom:1px solid #eee;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums} .null{color:#999;font-style:italic}
.warn{color:#8a5300} img{max-width:100%;height:auto;display:block;margin:0.5em 0}
.meta{color:#666;font-size:0.9em} figure{margin:1em 0} figcaption{color:#555;font-size:0.9em}
"""

_INDEX_ROWS = (
    ("cm", "center of moment Cm (Formula 1)", "fraction of torso"),
    ("torsion_ratio", "torsion ratio (shoulder yaw / hip yaw)", ""),
    ("shoulder_hip_ratio", "shoulder / hip size ratio", ""),
    ("period_s", "gait period", "s"),
    ("cutting_torsion_deg", "Cutting torsion index (angle A - angle B)", "deg"),
)


#: what the Cm row means, by the kind of widths (docs/conventions.md, "Which Cm")
_Q = JOINT_CENTRE_CM / (1 - JOINT_CENTRE_CM)  # the s/h of the threshold
_CM_NOTE = {
    "joint-centre": (
        f"Cm widths: joint centres (Cm >= {JOINT_CENTRE_CM:.2f}: the shoulder points are at "
        f"least {_Q:.2f} times as far apart as the hip points, as joint centres of real "
        "skeletons and mocap are). The thesis's 49 % (female) and 52 % (male) are Cutting, "
        "Proffitt & Kozlowski's body widths (s/h 0.99 and 1.10), so this Cm is not placed "
        "against them; six real CMU walks give 0.646-0.675 (sex not labelled)."
    ),
    "body-width": (
        f"Cm widths: body widths (Cm < {JOINT_CENTRE_CM:.2f}), the thesis's definition: its "
        "points lie on shoulder and hip circles whose diameters are the body widths; compare "
        "with 49 % (female) and 52 % (male) (Cutting, Proffitt & Kozlowski 1978, Table 1)."
    ),
    None: "Cm widths: unknown (Cm not identifiable).",
}


def _png(fig) -> str:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=80, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _num(e, digits=4) -> tuple[str, str]:
    if not isinstance(e, dict) or e.get("value") is None:
        return '<span class="null">not identifiable</span>', ""
    s = e.get("stderr")
    return f"{e['value']:.{digits}g}", ("" if s is None else f"{s:.2g}")


def _plots(traj, fit_result, result) -> list[tuple[str, str]]:
    """(caption, data URI) of each figure of the report."""
    from matplotlib.figure import Figure

    from .. import plot as gp

    out = []

    def fig_of(size, draw, caption):
        fig = Figure(figsize=size)
        try:
            draw(fig.add_subplot())
            out.append((caption, _png(fig)))
        except GaitfitError as e:  # a plot that cannot be drawn is skipped, with the reason
            out.append((f"{caption} (not drawn: {e})", ""))

    fig_of((7.0, 2.6), lambda ax: gp.plot_scales(result, ax=ax), "The walker on the two scales")
    fig_of(
        (7.5, 3.5),
        lambda ax: gp.plot_trajectory(traj, ax=ax, figure_at=[0, traj.n_frames // 2]),
        "Joint paths, seen from the walker's right (2D: as the camera saw them)",
    )
    fig_of(
        (7.5, 6.0),
        lambda ax: gp.plot_fit(traj, fit_result, ax=ax),
        "Fitted model (lines) against the data (dots), per joint",
    )
    fig_of(
        (7.0, 3.0),
        lambda ax: gp.plot_residuals(traj, fit_result, ax=ax),
        "Residuals per joint",
    )
    fig_of(
        (6.0, 3.8),
        lambda ax: gp.plot_excursion_ellipses(fit_result.params, ax=ax),
        "Shoulder and hip excursions of the fitted walker (Figure 6; dashed: Table 1)",
    )
    return out


def report_html(result: dict, plots: list[tuple[str, str]], *, title: str | None = None) -> str:
    """The HTML text of a report from a result JSON object and ``(caption, data URI)``
    plots.  Pure: no files are read or written."""
    from .. import __version__

    esc = html.escape
    name = str(result.get("input"))
    title = title or f"gaitfit report: {Path(name).name}"
    rows = []
    kind = result["cm_widths"] if "cm_widths" in result else cm_widths(result.get("cm"))
    for key, label, unit in _INDEX_ROWS:
        if key == "cm":
            label = f"{label}: {cm_label(kind)}"
        v, s = _num(result.get(key))
        rows.append(
            f"<tr><td>{esc(label)}</td><td class='num'>{v}</td><td class='num'>{s}</td>"
            f"<td>{esc(unit)}</td></tr>"
        )
    rot = []
    for part in ("shoulder", "hip"):
        cells = []
        for ax in "xyz":
            v, s = _num(result.get(f"{part}_rotation_deg", {}).get(ax), 3)
            cells.append(f"<td class='num'>{v}</td><td class='num'>{s}</td>")
        rot.append(f"<tr><td>{part}</td>{''.join(cells)}</tr>")
    fit = result.get("fit", {})
    fit_rows = "".join(
        f"<tr><td>{esc(str(k))}</td><td class='num'>{esc(_fmt_fit(v))}</td></tr>"
        for k, v in fit.items()
    )
    warn = result.get("warnings") or []
    warn_html = (
        "<ul>" + "".join(f"<li class='warn'>{esc(w)}</li>" for w in warn) + "</ul>"
        if warn
        else "<p>none</p>"
    )
    figs = []
    for cap, uri in plots:
        img = f"<img alt='{esc(cap)}' src='{uri}'>" if uri else ""
        figs.append(f"<figure>{img}<figcaption>{esc(cap)}</figcaption></figure>")
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(title)}</title>
<link rel="icon" href="data:,">
<style>{_CSS}</style></head>
<body>
<h1>{esc(title)}</h1>
<p class="meta">input <code>{esc(name)}</code> &middot; gaitfit {esc(__version__)} &middot;
{esc(now)}</p>
<h2>Indices</h2>
<table><tr><th>index</th><th>value</th><th>stderr</th><th>unit</th></tr>
{"".join(rows)}</table>
<h2>Rotation amplitudes (deg)</h2>
<table><tr><th></th><th>x (roll)</th><th>stderr</th><th>y (yaw)</th><th>stderr</th>
<th>z (pitch)</th><th>stderr</th></tr>{"".join(rot)}</table>
<p class="meta" id="cm-widths">{esc(_CM_NOTE.get(kind, _CM_NOTE[None]))}</p>
<h2>Warnings</h2>{warn_html}
<h2>Fit</h2><table>{fit_rows}</table>
<h2>Plots</h2>
{"".join(figs)}
<p class="meta">Indices after McLaughlin (1994) and Cutting, Proffitt &amp; Kozlowski
(1978). Standard errors are from the fit's covariance (delta method); "not identifiable"
means the data cannot pin the index down.</p>
</body></html>
"""


def _fmt_fit(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_report(
    input_path,
    out_html,
    *,
    period_s=None,
    joints=None,
    asf=None,
    azimuth_deg=None,
    elevation_deg=None,
    facing=None,
    mapping=None,
) -> Path:
    """Analyse ``input_path`` and write one self-contained HTML page to ``out_html``.

    The result table is :func:`gaitfit.app.analyze.analyze_path`'s result JSON: the input
    is loaded (or tracked) and fitted once by the same :func:`~gaitfit.app.analyze.fit_input`,
    and that fit feeds the plots.  ``azimuth_deg`` / ``elevation_deg``: a known camera.  Raises
    :class:`~gaitfit.errors.GaitfitError` on bad input, before anything is written.
    """
    from .analyze import fit_input, input_result

    out = Path(out_html)
    if out.exists() and out.is_dir():
        raise GaitfitError(f"{out} is a directory; give a file name such as report.html")
    traj, res = fit_input(
        input_path,
        period_s=period_s,
        joints=joints,
        asf=asf,
        azimuth_deg=azimuth_deg,
        elevation_deg=elevation_deg,
        facing=facing,
        mapping=mapping,
    )
    # the result JSON exactly as analyze_path builds it (one fit, shared with plots)
    result = input_result(input_path, traj, res)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        page = report_html(result, _plots(traj, res, result))
    with atomic_path(out) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return out
