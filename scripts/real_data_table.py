"""Fit every real recording in ../shared/data/external and write docs/real_data.md.

Usage: ``python scripts/real_data_table.py [--out docs/real_data.md] [--json FILE]
[--from-json FILE] [--external DIR]``.  The data are read in place (never copied into the
repository; ``--external`` points at them from a worktree); see the external README for
their sources and terms.  Beside each fit the direct, model-free estimate
(:func:`gaitfit.direct.direct_indices`) is computed on the same frames the fit kept.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import re
import time
import warnings
from pathlib import Path

import numpy as np

from gaitfit.results import format_entry

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = REPO / ".." / "shared" / "data" / "external"
CMU = tuple(
    f"cmu-mocap/{n}"
    for n in (
        "02_01.c3d",
        "35_01.amc",
        "07_01.bvh",
        "08_02.bvh",
        "16_58.bvh",
        "39_10.bvh",
        "131_01.bvh",
    )
)
KINECT_SEX = {
    "002": "M",
    "006": "M",
    "017": "M",
    "009": "F",
    "011": "F",
    "019": "F",
}
KINECT = tuple(f"kinectgait/Person{k}_walk1.txt" for k in KINECT_SEX)
FILES = CMU + KINECT
# indices compared between the Kinect men and women (value paths in the result JSON)
SEX_INDICES = (
    ("period_s", ("period_s",)),
    ("shoulder roll x (deg)", ("shoulder_rotation_deg", "x")),
    ("shoulder yaw y (deg)", ("shoulder_rotation_deg", "y")),
    ("shoulder pitch z (deg)", ("shoulder_rotation_deg", "z")),
    ("Cm", ("cm",)),
    ("torsion ratio", ("torsion_ratio",)),
)


def fitted_frames(res: dict, n: int) -> tuple[int, int]:
    """The frames ``[start, stop)`` the fit kept (its "fitted frames A-B of N" warning,
    inclusive), or all ``n``."""
    for w in res.get("warnings", []):
        m = re.search(r"fitted frames (\d+)-(\d+) of (\d+)", w)
        if m:
            return int(m.group(1)), int(m.group(2)) + 1
    return 0, n


def analyse(rel: str, *, trim: str | None = None) -> dict:
    """Result JSON of one external file (optionally with 10 % of its frames cut), plus
    ``wall_s``, ``file`` (frames, fps, units of the whole recording) and ``direct`` (the
    model-free estimate on the frames the fit kept, or ``{"error": ...}``)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from gaitfit.app.analyze import analyze_trajectory, load_input

    path = EXTERNAL / rel
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = load_input(path)
    info = {"frames": traj.n_frames, "fps": float(traj.fps), "units": traj.units}
    n = traj.n_frames
    if trim == "first":
        traj = traj.slice(n // 10, None)
    elif trim == "last":
        traj = traj.slice(None, n - n // 10)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = analyze_trajectory(traj, input_name=rel)
    res["wall_s"] = time.perf_counter() - t0
    res["file"] = info
    add_direct(res, traj)
    return res


def add_direct(res: dict, traj) -> None:
    """``res["direct"]``: the model-free estimate on the frames the fit kept (the fit's
    period where the direct estimate's own period finder fails; ``{"error"}`` if both
    fail)."""
    from gaitfit.direct import direct_indices
    from gaitfit.errors import GaitfitError

    a, b = fitted_frames(res, traj.n_frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res["direct"] = direct_indices(traj.slice(a, b))
        except GaitfitError as e:
            T = res["period_s"]["value"]
            try:
                res["direct"] = direct_indices(traj.slice(a, b), period_s=T)
                res["direct"]["warnings"].insert(0, f"period from the fit ({e})")
                res["direct"]["period_from_fit"] = True
            except GaitfitError as e2:
                res["direct"] = {"error": str(e2)}
    res["direct"]["frame_range"] = [a, b]


def value(res: dict, path) -> float | None:
    """The value at ``path`` (e.g. ``("hip_rotation_deg", "y")``) or None."""
    e = res
    for k in path:
        e = e[k]
    return e["value"]


def _fmt(e, d=2) -> str:
    return format_entry(e, d)


def sex_separation(results: dict) -> list[dict]:
    """Per index: men's and women's values, the difference of means over the pooled SD
    (Hedges' g without correction), and whether some threshold splits 3 vs 3 exactly.

    With 3 vs 3 subjects an exact split in a given direction happens by chance with
    probability 1/20 (2/20 either way) for any index: no significance is claimed.
    """
    out = []
    for name, path in SEX_INDICES:
        vals = {k: value(results[f"kinectgait/Person{k}_walk1.txt"], path) for k in KINECT_SEX}
        m = [v for k, v in vals.items() if KINECT_SEX[k] == "M" and v is not None]
        f = [v for k, v in vals.items() if KINECT_SEX[k] == "F" and v is not None]
        row = {"index": name, "values": vals, "n_m": len(m), "n_f": len(f)}
        if len(m) >= 2 and len(f) >= 2:
            sp = math.sqrt(
                ((len(m) - 1) * np.var(m, ddof=1) + (len(f) - 1) * np.var(f, ddof=1))
                / (len(m) + len(f) - 2)
            )
            row["mean_m"], row["mean_f"] = float(np.mean(m)), float(np.mean(f))
            row["std_diff"] = (row["mean_m"] - row["mean_f"]) / sp if sp > 0 else None
            row["exact_split"] = bool(min(m) > max(f) or max(m) < min(f))
            # permutation p: share of the 20 labellings whose |mean diff| >= the observed
            allv = m + f
            obs = abs(np.mean(m) - np.mean(f))
            hits = 0
            combos = list(itertools.combinations(range(len(allv)), len(m)))
            for c in combos:
                a = [allv[i] for i in c]
                b = [allv[i] for i in range(len(allv)) if i not in c]
                hits += abs(np.mean(a) - np.mean(b)) >= obs - 1e-12
            row["perm_p"] = hits / len(combos)
        out.append(row)
    return out


def _kinect_meta() -> dict:
    rows = {}
    with open(EXTERNAL / "kinectgait" / "person-data-subset.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            rows[r["Individual"][-3:]] = r
    return rows


def _table(results: dict) -> list[str]:
    head = (
        "| file | frames (fitted) | fps | units | rms residual | period (s) | Cm | "
        "shoulder/hip ratio | shoulder yaw (°) | hip yaw (°) | hip pitch (°) | torsion ratio | "
        "Cutting torsion (°) | wall (s) |"
    )
    lines = [head, "|" + "---|" * 14]
    for rel in FILES:
        r = results[rel]
        f = r["fit"]
        lines.append(
            f"| {Path(rel).name} | {r['file']['frames']} ({f['frames']}) | "
            f"{r['file']['fps']:g} | {f['units']} | {f['rms_residual']:.3g} | "
            f"{_fmt(r['period_s'], 3)} | {_fmt(r['cm'], 3)} | "
            f"{_fmt(r['shoulder_hip_ratio'])} | {_fmt(r['shoulder_rotation_deg']['y'], 1)} | "
            f"{_fmt(r['hip_rotation_deg']['y'], 1)} | {_fmt(r['hip_rotation_deg']['z'], 1)} | "
            f"{_fmt(r['torsion_ratio'])} | "
            f"{_fmt(r['cutting_torsion_deg'], 1)} | {r['wall_s']:.0f} |"
        )
    return lines


def _warnings(results: dict) -> list[str]:
    lines = []
    for rel in FILES:
        lines.append(f"- **{Path(rel).name}**:" + ("" if results[rel]["warnings"] else " none"))
        for w in results[rel]["warnings"]:
            lines.append(f"  - {w}")
    return lines


def _sex_table(results: dict) -> list[str]:
    meta = _kinect_meta()
    sep = sex_separation(results)
    lines = [
        "| subject | sex | height (m) | " + " | ".join(s["index"] for s in sep) + " | rms (m) |",
        "|" + "---|" * (len(sep) + 4),
    ]
    for k, sex in KINECT_SEX.items():
        r = results[f"kinectgait/Person{k}_walk1.txt"]
        cells = []
        for _name, path in SEX_INDICES:
            e = r
            for p in path:
                e = e[p]
            cells.append(_fmt(e, 3 if path == ("period_s",) else 1))
        lines.append(
            f"| {k} | {sex} | {meta.get(k, {}).get('Height', '?')} | "
            + " | ".join(cells)
            + f" | {r['fit']['rms_residual']:.3f} |"
        )
    lines += [
        "",
        "| index | n (M vs F) | mean M | mean F | (M−F)/pooled SD | exact 3-3 split | "
        "permutation p (of 20) |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in sep:
        if "mean_m" not in s:
            lines.append(f"| {s['index']} | {s['n_m']} vs {s['n_f']} | – | – | – | – | – |")
            continue
        sd = "–" if s["std_diff"] is None else f"{s['std_diff']:+.2f}"
        lines.append(
            f"| {s['index']} | {s['n_m']} vs {s['n_f']} | {s['mean_m']:.3g} | "
            f"{s['mean_f']:.3g} | {sd} | {'yes' if s['exact_split'] else 'no'} | "
            f"{s['perm_p']:.2f} |"
        )
    return lines


INTRO = """# Real walking data: what the fit finds

Generated by `scripts/real_data_table.py` (do not edit by hand) from the recordings in
`../shared/data/external/` (read in place; see its README).  Each file goes through
`gaitfit analyze` (`gaitfit.app.analyze.analyze_path`): values are ± one standard error (delta
method, inflated for the residuals' lag-1 autocorrelation); `null` means the fit withheld
the index (a warning below says why).  Residuals are in the file's units (mm for the C3D,
m elsewhere).  "frames (fitted)": real recordings hold standing, turns and non-gait moves,
so the fit keeps the longest stretch of steady walking (see the warnings).  Wall time is
that run's fit on a shared, loaded 2-core machine (the first fit of each frame-count
bucket includes JAX compilation, ~20-40 s).
"""

LITERATURE = """## Against the thesis and the literature

The thesis's synthetic walkers carry torsion ratios (shoulder yaw : hip yaw) of 4:1 for
men and 1:4 for women.  In real walking the pelvis usually yaws *more* than the thorax:
transverse-plane pelvis rotation is about ±4-10° and thorax rotation a few degrees, in
anti-phase at comfortable speed.  The external README's quick marker measurement on CMU
02_01 gives pelvis (waist markers) ±7.9° against shoulder line ±2.5°, r = −0.35, so a real
torsion ratio near 0.3 whatever the walker's sex.  What the fit shows:

{cmu_text}

- **Yaw**: over the six plain CMU walks the fitted torsion ratio runs from 0.15 ± 0.08
  (02_01: hip yaw 7.0°, shoulder 1.0°, the ordering of the README's marker measurement
  of ±7.9° vs ±2.5°) to 1.33 ± 0.48 (35_01), each within 5 % of the direct estimate
  beside it (table above; the 3D fit weights the limbs 0.1, `docs/conventions.md`,
  "Limb weight in 3D").  Four of the six lie below 1 (hips yawing more than the
  shoulders); 35_01 (1.33) and 16_58 (1.30) lie above.  None is near Table 4's male
  torsion of 4.00; they run from below its 0.25 level (02_01) to just above 1.  CMU does not
  label sex, so this says nothing about the thesis's sex split, only that real walkers'
  torsion ratios sit in 0.1-1.4 with hip yaws of 3-7° and shoulder yaws of 1-5°.
- **Shoulders vs hips in size**: the CMU walkers' shoulder/hip ratio is 1.85-2.03 (Cm
  0.65-0.67).  The "hips" here are hip *joint centres* (Bell, Pedersen & Brand 1990 regression from the
  pelvis markers for the C3D, skeleton joints for the AMC), which are much narrower
  than the pelvis surface, so this is not Cutting's shoulder-vs-hip width and should not
  be read against his Cm values.
- **Stability** (tests/test_real_data.py): with the first or last 10 % of the frames cut
  (02_01, 35_01, Person002) every non-null index moves by less than the combined stderr
  of the two fits.
- **Hip pitch** (the model's constant forward tilt of the hips) is withheld on every real
  file.  To first order it moves the joints as a body tilt plus a constant flexion of
  both thighs does, and both of those are fitted, so only second-order terms (the pitch
  times the roll, yaw and limb angles) tell it apart: its variance is 4000-13000 times
  what it would be with the other parameters known, on synthetic and real walkers
  alike.  On synthetic walkers (white residuals) that suffices, and the hip pitch comes
  back with a calibrated stderr (tests/test_fit.py).  Real walkers' misfit is strongly
  correlated in time and drives those terms instead: before the fit withheld it, 35_01
  gave −26.5 ± 8.4° on all frames, −0.7 ± 11.2° with the first 10 % cut and
  −29.0 ± 8.4° with the last 10 % cut (02_01: −7.8 ± 8.0, −17.6 ± 8.3 and −6.0 ± 8.9°).
  One such misfit: the pelvis obliquity of both CMU walkers runs about 45° out of phase
  with the model's (35_01: a 3.6° component in phase with the model's roll and a 3.7°
  one in phase with its yaw), and the fit partly absorbs it by trading hip pitch against
  body tilt (freeing those phases would move the 35_01 hip pitch by about 11°).  The fit
  now withholds the hip pitch when it is this degenerate (variance inflation > 1000)
  and the residuals' lag-1 autocorrelation exceeds 0.5, or when its stderr exceeds both
  2° and its value.
- **131_01** (stylised start-walk-stop): only 284 frames (about 2 cycles) are steady
  walking; the rest are dance-like moves.  The fit leaves 11 cm RMS; it resolves Cm and
  both yaws, and its torsion ratio (0.64 ± 0.40) disagrees with the direct one (1.47)
  by 2.1 combined stderr, which the result's warnings say (the two periods differ:
  1.25 s fitted, 1.07 s direct).
- **Residuals**: the flexible analysis model leaves 11-14 mm RMS over all joints on the
  plain CMU walks (02_01.c3d: 13.9 mm, 8.3 mm on the head, shoulders and hips, which
  the fit weights 10x the limbs; issue 13 asks <= 8 mm) with strongly time-correlated residuals
  (lag-1 r ~0.95), and the stderrs are inflated for it.  No periodic model can do much
  better: every joint coordinate fitted on its own with 12 harmonics and a cubic drift
  leaves 9.3 mm on 02_01 (7-8 mm on the others) at lag-1 r 0.95-0.98
  (`python scripts/residual_bound.py`): real gait varies from cycle to cycle, and at
  120 fps that variation is smooth from frame to frame (`docs/conventions.md`).
"""

KINECT_TEXT = """## The six KinectGait walkers by sex

Six subjects (3 M, 3 F), one walk each.  Kinect v1 hip joints are only 7-13 cm apart and
jitter by 2-3 cm from frame to frame, so the fit withholds every hip-based index (hip
rotations, Cm, shoulder/hip ratio, torsion ratio) for them; only the period and the
shoulder rotations remain.  The sensor turns to follow each walker on a semicircle, and
each walker stands, walks, turns back and walks again: the fit keeps the longest steady
stretch (7-10 s).

{sex_table}

How to read this: with 3 vs 3 subjects the smallest possible permutation p is 0.10
(2 of 20 labellings), and an exact 3-3 split by some threshold happens by chance with
probability 0.10 for *each* index, so nothing here is evidence of a sex difference; six
subjects cannot show one.  Three indices were compared, so the chance that at least
one splits the sexes exactly is larger still.  The shoulder-pitch split (men leaning
slightly forward, women slightly back) rests on per-subject values that are each within
about one stderr of zero.  The shoulder yaw is unresolved for every Kinect subject.  The
period does not follow height either: the tallest subject (006, 1.90 m) has the shortest
cycle.  The Kinect residuals (7-12 cm RMS) are those of a noisy skeleton whose far-side
limbs are inferred and whose left/right labels swap at times, not of the model alone.
"""

SOURCES = """## Data sources and terms

- **CMU Graphics Lab Motion Capture Database** (02_01.c3d, 35.asf/35_01.amc,
  07_01.bvh, 08_02.bvh, 16_58.bvh, 39_10.bvh, 131_01.bvh): "The data used in this project was obtained from mocap.cs.cmu.edu. The
  database was created with funding from NSF EIA-0196217."  Free for research and in
  products; not to be resold.  CMU does not label subjects' sex.  131_01 is a stylised
  "start walk stop" (Michael Jackson styled motions), not natural gait.
- **KinectGait** (Person002/006/009/011/017/019, first walk): Andersson, V.O. & Araujo,
  R.M. (2015) "Person Identification Using Anthropometric and Gait Data from Kinect
  Sensor", AAAI-29, pp. 425-431; data from https://github.com/Vortander/KinectGait
  (no explicit licence on the data: used here only as test data, not redistributed).
"""


def _cmu_text(results: dict) -> str:
    lines = []
    for rel in CMU:
        r = results[rel]
        lines.append(
            f"- **{Path(rel).name}**: shoulder yaw {_fmt(r['shoulder_rotation_deg']['y'], 1)}°, "
            f"hip yaw {_fmt(r['hip_rotation_deg']['y'], 1)}°, torsion ratio "
            f"{_fmt(r['torsion_ratio'])}, Cm {_fmt(r['cm'], 3)}."
        )
    return "\n".join(lines)


NATURAL = tuple(r for r in CMU if "131_01" not in r)  # 131_01 is a stylised walk


def _dget(res: dict, path) -> dict | None:
    d = res.get("direct", {})
    if "error" in d:
        return None
    for k in path:
        d = d[k]
    return d


def _pair(res: dict, path, d=2) -> str:
    e = res
    for k in path:
        e = e[k]
    return f"{_fmt(e, d)} | {_fmt(_dget(res, path), d)}"


def _direct_table(results: dict) -> list[str]:
    cols = (
        ("period (s)", ("period_s",), 3),
        ("shoulder yaw (°)", ("shoulder_rotation_deg", "y"), 1),
        ("hip yaw (°)", ("hip_rotation_deg", "y"), 1),
        ("torsion ratio", ("torsion_ratio",), 2),
        ("Cm", ("cm",), 3),
        ("shoulder roll (°)", ("shoulder_rotation_deg", "x"), 1),
        ("hip roll (°)", ("hip_rotation_deg", "x"), 1),
        ("shoulder pitch (°)", ("shoulder_rotation_deg", "z"), 1),
    )
    head = "| file | frames |" + "".join(f" {c} fit | direct |" for c, _, _ in cols)
    head += " yaw phase S−H (°) |"
    lines = [head, "|" + "---|" * (3 + 2 * len(cols))]
    for rel in FILES:
        r = results[rel]
        d = r.get("direct", {})
        a, b = d.get("frame_range", [0, r["file"]["frames"]])
        cells = [_pair(r, path, dd) for _, path, dd in cols]
        ph = _dget(r, ("yaw_phase_deg",))
        ph = "–" if ph is None or ph["value"] is None else f"{ph['value']:.0f}"
        if "error" in d:
            ph = f"direct: {d['error']}"
        if d.get("period_from_fit"):
            cells[0] = cells[0].rsplit(" | ", 1)[0] + " | (fit's)"
        lines.append(f"| {Path(rel).name} | {a}-{b - 1} | " + " | ".join(cells) + f" | {ph} |")
    return lines


def _direct_text(results: dict) -> str:
    nat = {Path(r).name: results[r] for r in NATURAL}
    tr = {k: _dget(v, ("torsion_ratio",)) for k, v in nat.items()}
    vals = {k: e["value"] for k, e in tr.items() if e and e["value"] is not None}
    sy = {k: _dget(v, ("shoulder_rotation_deg", "y"))["value"] for k, v in nat.items()}
    hy = {k: _dget(v, ("hip_rotation_deg", "y"))["value"] for k, v in nat.items()}
    tot = [sy[k] + hy[k] for k in nat]
    below = sorted(k for k, v in vals.items() if v < 1)
    inside = [k for k, v in vals.items() if 0.25 <= v <= 4.0]
    fit_tr = {k: v["torsion_ratio"]["value"] for k, v in nat.items()}
    fit_vals = [v for v in fit_tr.values() if v is not None]
    ph = [_dget(v, ("yaw_phase_deg",))["value"] for v in nat.values()]
    kin = {
        Path(r).name[:9]: _dget(results[r], ("shoulder_rotation_deg", "y"))
        for r in KINECT
        if _dget(results[r], ("shoulder_rotation_deg", "y")) is not None
    }
    kin = {k: e for k, e in kin.items() if e["value"] is not None}
    n_roll = sum(
        (_dget(v, (part, "x"))["value"] or 0) > (v[part]["x"]["value"] or 0)
        for v in nat.values()
        for part in ("shoulder_rotation_deg", "hip_rotation_deg")
    )
    zmax = max(abs(e["value"]) / e["stderr"] for e in kin.values() if e["stderr"])
    lines = [
        f"- **Direct torsion ratios of the {len(nat)} natural CMU walks**: "
        + ", ".join(f"{k} {_fmt(tr[k])}" for k in nat if tr[k] and tr[k]["value"] is not None)
        + f"; median {np.median(list(vals.values())):.2f}, range "
        f"{min(vals.values()):.2f}-{max(vals.values()):.2f}; {len(below)} of {len(vals)} "
        "below 1 (the hips yawing more than the shoulders).  The fit's torsion ratios of "
        f"the same walks: median {np.median(fit_vals):.2f}, range {min(fit_vals):.2f}-"
        f"{max(fit_vals):.2f} ({len(fit_vals)} resolved).",
        f"- Shoulder yaw {min(sy.values()):.1f}-{max(sy.values()):.1f}°, hip yaw "
        f"{min(hy.values()):.1f}-{max(hy.values()):.1f}° (first-harmonic amplitudes about "
        "the local heading), together "
        f"{min(tot):.1f}-{max(tot):.1f}°.  The thesis's patterns share 8.13° between the "
        "two, 6.5 : 1.6 for its male walker (ratio 4) and 1.6 : 6.5 for its female one "
        f"(0.25).  {len(inside)} of the {len(vals)} real ratios lie between those two "
        f"patterns ({', '.join(k for k in vals if k not in inside) or 'none'} below "
        "the female one); none is near the male 4:1.  CMU does not label sex, so nothing "
        "here speaks to the thesis's sex split: it says that these real walkers' torsion "
        "ratios sit around or below 1.",
        "- The shoulders counter-rotate the pelvis: the shoulder yaw's phase minus the "
        f"hip yaw's is {', '.join(f'{abs(p):.0f}' for p in ph)}° (180 = exact "
        "anti-phase, which the thesis's model assumes).",
        f"- Rolls: the direct roll exceeds the fit's on {n_roll} of {2 * len(nat)} "
        "shoulder and hip rolls of these walks, by 0.1-1.2°.  The fitted roll has a free "
        "phase and is the first harmonic of the model's line angle, as the direct one "
        "is, so the phase is not the cause; the model's hip line also carries the legs "
        "and the shoulder line the arms, and the fit does not follow the lines' roll "
        "alone (on the model's own predicted joints the direct estimator gives back the "
        "fitted roll).  Not yet resolved (issue 13).",
        "- The bootstrap stderrs rest on only 2-3 whole cycles per CMU trial (the "
        "recordings are 2.5-3.3 cycles long), so they are rough: a bootstrap over two or "
        "three blocks is itself uncertain (on 8-cycle synthetic walkers with noise the "
        "truth lies within one stderr 62-64 % and within two 88-96 % of the time, "
        "tests/indices/test_direct.py).  The direct period gets a stderr only where at "
        "least 80 % of the resamples can place it; a resample of one repeated cycle "
        "cannot, so the 2-cycle trials have none.",
        "- The direct shoulder pitch is a magnitude (twice the twice-per-cycle harmonic of "
        "the torso line's sagittal tilt, over Cm), the fit's a signed amplitude.",
        "- **Kinect**: the direct estimate, like the fit, withholds every hip-based index "
        "(hip points 0.2-0.3 torso lengths apart that jitter: not joint centres).  Its "
        "shoulder yaws ("
        + ", ".join(f"{k[6:]} {_fmt(e, 1)}°" for k, e in kin.items())
        + f"): none is more than {zmax:.1f} stderrs from zero, unresolved as in the fit.",
    ]
    return "\n".join(lines)


DIRECT_INTRO = """## Direct, model-free estimate beside the fit

`gaitfit.direct.direct_indices` reads the indices straight off the joints (DESIGN.md's
definitions, no walker model): the first-harmonic amplitude, at the gait frequency, of the
shoulder and hip lines' angles about the local heading (the derivative of a smooth fit to
the pelvis path), a cycle bootstrap for the stderr, Cm from the joint-centre widths.  It
runs on the frames the fit kept (column "frames").  On thesis-model walkers it gives back
the walker's own yaws and rolls within 0.1° (tests/indices/test_direct.py).  Each pair of
columns is fit | direct; the last column is the phase of the shoulder yaw minus the hip
yaw (180 = the shoulders counter-rotate the pelvis).  The direct hip pitch is not
measured (the hips' constant tilt cannot be told apart from the trunk's lean without the
model).
"""


def render(results: dict) -> str:
    """docs/real_data.md from the results of every file."""
    parts = [
        INTRO,
        "## Results per trial\n",
        "\n".join(_table(results)),
        "",
        DIRECT_INTRO,
        "\n".join(_direct_table(results)),
        "",
        "What real torsion ratios look like:\n",
        _direct_text(results),
        "\nWarnings per trial (fit):\n",
        "\n".join(_warnings(results)),
        "",
        LITERATURE.format(cmu_text=_cmu_text(results)),
        KINECT_TEXT.format(sex_table="\n".join(_sex_table(results))),
        SOURCES,
    ]
    return "\n".join(parts)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "real_data.md"))
    ap.add_argument("--json", default=None, help="also write the result JSON here")
    ap.add_argument("--from-json", default=None, help="render saved results (no fitting)")
    ap.add_argument("--external", default=None, help="the external data directory")
    ap.add_argument(
        "--redo-direct", action="store_true", help="with --from-json: recompute `direct`"
    )
    a = ap.parse_args(argv)
    if a.external:
        global EXTERNAL
        EXTERNAL = Path(a.external)
    results = {}
    if a.from_json:
        results = json.loads(Path(a.from_json).read_text())
    if a.redo_direct:
        from gaitfit.app.analyze import load_input

        for rel in FILES:
            if rel in results:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    add_direct(results[rel], load_input(EXTERNAL / rel))
    for rel in FILES:
        if rel not in results:
            results[rel] = analyse(rel)
            print(f"{rel}: {results[rel]['wall_s']:.1f} s", flush=True)
    Path(a.out).write_text(render(results))
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
