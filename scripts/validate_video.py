"""Validate the 2D fit over camera views (issue 14).

``joints``: the thesis's walkers (Table 4 patterns) synthesized, projected exactly at
azimuths 0-180 deg (15 deg steps), Gaussian pixel noise added, fitted in 2D with the
view unknown and known; prints per view the torsion ratio and Cm against the truth, in
stderr units (``|z| <= 1`` is +-1 se coverage), or "withheld".

``video``: each real 3D walker in ``../shared/data/external`` rendered at 0/30/45/60/90
deg (``gaitfit.video.render.render_video``; no and depth occlusion, noise 0 and 3),
tracked, fitted in 2D (view unknown and ``--azimuth`` given), compared with the
model-free 3D estimate :func:`gaitfit.direct.direct_indices` of the same recording.

``labels``: the tracker's labels of the natural CMU walks (``WALKS`` of
``scripts/make_track_template.py``) rendered at 30/45/60 deg, 120 Hz and every 4th
frame (30 fps), noise 3, without and with depth occlusion, scored against the render
truth (share of (frame, joint) right: a seen joint within 1 px of its dot, a hidden one
NaN; mirrored: on the other side's dot; legs NaN while their dot is drawn).
``--templates loo`` (default) labels walk k with the real template built without walk
k (leave-one-out), ``shipped`` with the package's templates (which contain walk k),
``thesis`` with the thesis walker alone.

    PYTHONPATH=$PWD python scripts/validate_video.py joints [--patterns 1.10-4.00 ...]
    PYTHONPATH=$PWD python scripts/validate_video.py video FILE.c3d [...]
    PYTHONPATH=$PWD python scripts/validate_video.py labels [--templates loo|shipped|thesis]

``cmu``: each real CMU walk (``scripts/make_population_prior.py``'s list) projected
exactly (``gaitfit.video.render.render_truth``, no occlusion) at 0/30/45/60/90 deg with
0.5 px noise at 30 fps (every 4th frame of the 120 fps recordings), fitted in 2D with the view given and unknown, against the model-free 3D
Cm and torsion of the same recording, with the default model choice
(``FitOptions(population_prior="auto")``); ``--prior loo`` (default) fits walk k with
the population prior built without it, ``all`` with the package's, ``none`` with the
thesis model alone (``population_prior=False``).  The ``video`` mode's ``--stride 4``
renders the 120 Hz walks at 30 fps; its ``--prior loo`` (default) likewise leaves the
walk out of the population prior.

    PYTHONPATH=$PWD python scripts/validate_video.py cmu [--prior loo|all|none]

Prints a Markdown table (``docs/video_validation.md`` holds the results).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from gaitfit import runtime
from gaitfit.core.trajectory import Trajectory
from gaitfit.errors import GaitfitError
from gaitfit.fitting import fit
from gaitfit.model.camera import Camera, project
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize


def projected(traj3d: Trajectory, az: float, el: float, noise_px: float, seed: int, scale=110.0):
    """Exact orthographic image joints (px, y down) of a 3D body-frame trajectory."""
    cam = Camera(azimuth_deg=az, elevation_deg=el, scale=scale, image_size=(640, 480))
    pos = np.asarray(project(cam, np.asarray(traj3d.positions)))
    if noise_px > 0:
        pos = pos + np.random.default_rng(seed).normal(scale=noise_px, size=pos.shape)
    return Trajectory(
        positions=pos, times=np.asarray(traj3d.times), fps=traj3d.fps, units="px", coords="image"
    )


def every_nth(traj: Trajectory, stride: int) -> Trajectory:
    """Every ``stride``-th frame (a 120 Hz recording at 30 fps: ``stride`` 4)."""
    if stride <= 1:
        return traj
    return Trajectory(
        positions=np.asarray(traj.positions)[::stride],
        times=np.asarray(traj.times)[::stride],
        fps=traj.fps / stride,
        units=traj.units,
        coords=traj.coords,
    )


def _z(est, truth):
    v, s = est.get("value"), est.get("stderr")
    if v is None:
        return None
    return (v - truth) / s if s else float("inf")


def _cell(entry, truth, digits=3):
    if entry.get("value") is None:
        return "withheld"
    z = _z(entry, truth)
    return f"{entry['value']:.{digits}f} ± {entry['stderr']:.{digits}f} ({z:+.1f} se)"


def sweep_joints(names, azimuths, noise_px, cycles, known):
    from gaitfit.results import result_json

    rows = []
    for name in names:
        params = pattern(name, torso_length=1.0)
        t3 = synthesize(params, fps=30.0, cycles=cycles)
        for az in azimuths:
            obs = projected(t3, az, 0.0, noise_px, seed=int(az))
            kw = {"azimuth_deg": az, "elevation_deg": 0.0} if known else {}
            t0 = time.perf_counter()
            try:
                res = fit(obs, **kw)
                r = result_json(res, name)
            except GaitfitError as e:
                rows.append((name, az, f"error: {e}", "", "", ""))
                continue
            dt = time.perf_counter() - t0
            views = "; ".join(w.split(":")[0] for w in r["warnings"] if "view" in w)
            raw = res.extra.get("withheld", {}).get("torsion_ratio")
            if raw is not None and raw.get("value") is not None:
                views += " [withheld: " + _cell(raw, float(params.torsion_ratio)) + "]"
            rows.append(
                (
                    name,
                    az,
                    _cell(r["torsion_ratio"], float(params.torsion_ratio)),
                    _cell(r["cm"], float(params.cm), 4),
                    f"{r['fit']['azimuth_deg']:.1f}",
                    f"{dt:.2f}s {views}",
                )
            )
            print(" | ".join(str(c) for c in rows[-1]), flush=True)
    return rows


def validate_video(paths, azimuths, noises, occlusions, known_modes, stride=1, loo=True):
    from gaitfit.app.analyze import analyze_path
    from gaitfit.direct import direct_indices
    from gaitfit.fitting import FitOptions
    from gaitfit.io import read_trajectory
    from gaitfit.video.render import render_video

    rows = []
    for path in paths:
        t3 = every_nth(read_trajectory(path), stride)
        try:
            ref = direct_indices(t3)
        except GaitfitError:  # e.g. 131_01: standing and stylised moves around the walk
            # the 3D fit's own period and steady window, as `gaitfit analyze` uses them
            res3 = fit(t3)
            w = res3.extra.get("window") or (0, t3.n_frames)
            part = Trajectory.from_array(
                np.asarray(t3.positions)[w[0] : w[1]], fps=t3.fps, units=t3.units
            )
            ref = direct_indices(part, period_s=res3.indices["period_s"]["value"])
        ref_cm = ref["cm"]["value"] if isinstance(ref["cm"], dict) else ref["cm"]
        ref_tr = (
            ref["torsion_ratio"]["value"]
            if isinstance(ref["torsion_ratio"], dict)
            else ref["torsion_ratio"]
        )
        # a leave-one-out population prior for the CMU walks in it (the shipped one
        # contains each of them)
        opts = FitOptions(population_exclude=(Path(path).stem,)) if loo else None
        for az in azimuths:
            for occ in occlusions:
                for noise in noises:
                    with tempfile.TemporaryDirectory() as d:
                        vid = Path(d) / "walk.mkv"
                        cam = Camera(azimuth_deg=az, image_size=(640, 480))
                        render_video(t3, cam, vid, noise=noise, seed=0, occlusion=occ)
                        for known in known_modes:
                            kw = {"azimuth_deg": az, "elevation_deg": 0.0} if known else {}
                            t0 = time.perf_counter()
                            try:
                                r = analyze_path(vid, options=opts, **kw)
                            except GaitfitError as e:
                                rows.append((Path(path).name, az, occ, noise, known, str(e)))
                                continue
                            dt = time.perf_counter() - t0
                            cm, tr = r["cm"]["value"], r["torsion_ratio"]["value"]
                            se_cm, se_tr = r["cm"]["stderr"], r["torsion_ratio"]["stderr"]
                            rows.append(
                                (
                                    Path(path).name,
                                    az,
                                    occ,
                                    noise,
                                    "given" if known else "fitted",
                                    f"{ref_cm:.3f}",
                                    "withheld" if cm is None else f"{cm:.3f} ± {se_cm:.3f}",
                                    f"{ref_tr:.3f}",
                                    "withheld" if tr is None else f"{tr:.3f} ± {se_tr:.3f}",
                                    "" if tr is None else f"{100 * (tr / ref_tr - 1):+.0f} %",
                                    "" if cm is None else f"{cm - ref_cm:+.3f}",
                                    f"{r['fit']['azimuth_deg']:.1f}",
                                    str(r["fit"].get("model")),
                                    f"{dt:.1f}s",
                                )
                            )
                            print("| " + " | ".join(str(c) for c in rows[-1]) + " |", flush=True)
    return rows


def _template_script():
    import importlib.util

    path = Path(__file__).resolve().parent / "make_track_template.py"
    spec = importlib.util.spec_from_file_location("_make_track_template", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def label_accuracy(traj3d, az, occlusion, noise, templates=None, tol=1.0):
    """``(right, mirrored, legs NaN while seen, fitted azimuth, left/right method)`` of
    :func:`gaitfit.video.track.track_frames` on a rendered 3D walker (see ``labels``)."""
    from gaitfit.core.trajectory import JOINT_INDEX
    from gaitfit.video.render import render_frames, render_truth
    from gaitfit.video.template import MIRROR
    from gaitfit.video.track import track_frames

    cam = Camera(azimuth_deg=az, image_size=(640, 480))
    truth = render_truth(traj3d, cam, occlusion=occlusion)
    frames = render_frames(traj3d, cam, truth=truth, noise_sd=noise, seed=1)
    res = track_frames(frames, traj3d.fps, templates=templates)
    P, G, V = np.asarray(res.trajectory.positions), truth.positions, truth.visible
    have = np.isfinite(P[..., 0])
    good = have & (np.linalg.norm(P - G, axis=-1) < tol)
    mir = have & (np.linalg.norm(P - G[:, MIRROR], axis=-1) < tol) & (MIRROR != np.arange(13))
    legs = [JOINT_INDEX[j] for j in ("r_knee", "l_knee", "r_ankle", "l_ankle")]
    return (
        float(np.where(V, good, ~have).mean()),
        float(mir.mean()),
        float((V[:, legs] & ~have[:, legs]).mean()),
        float(res.azimuth_deg),
        res.lr_method,
    )


def validate_labels(mode, azimuths, occlusions, noise, data=None):
    from gaitfit import io as gio
    from gaitfit.video.template import from_coefficients, template3d

    mt = _template_script()
    data = mt.data_dir() if data is None else Path(data)
    rows = []
    for name in mt.WALKS:
        if mode == "loo":
            rest = [w for w in mt.WALKS if w != name]
            real = from_coefficients(mt.real_coefficients(rest, data=data))
            templates = (template3d("thesis"), real)
        else:
            templates = (template3d("thesis"),) if mode == "thesis" else None
        raw = gio.read_trajectory(data / name)
        for every in (1, 4):
            tr = Trajectory.from_array(
                np.asarray(raw.canonical().positions)[::every],
                fps=raw.fps / every,
                units=raw.units,
            )
            for occ in occlusions:
                for az in azimuths:
                    r, m, nan, fa, how = label_accuracy(tr, az, occ, noise, templates)
                    rows.append((name, f"{tr.fps:g}", occ, az, r, m, nan, fa, how))
                    print(
                        f"| {name} | {tr.fps:g} | {occ} | {az:g} | {r:.4f} | {m:.4f} "
                        f"| {nan:.4f} | {fa:.1f} | {how} |",
                        flush=True,
                    )
    ok = sum(r[4] >= 0.98 for r in rows)
    print(f"\n{ok} of {len(rows)} views >= 98 % right ({mode} templates)")


def sweep_cmu(names, azimuths, noise_px, prior, known_modes, fps=30.0):

    from make_population_prior import data_dir  # scripts/ is on sys.path (main)

    from gaitfit.direct import direct_indices
    from gaitfit.fitting import FitOptions
    from gaitfit.io import read_trajectory
    from gaitfit.video.render import render_truth

    d = data_dir()
    rows = []
    for name in names:
        t3 = read_trajectory(d / name).canonical()
        t3 = every_nth(t3, max(1, int(round(t3.fps / fps))))  # a video's frame rate
        ref = direct_indices(t3)
        ref_cm, ref_tr = ref["cm"]["value"], ref["torsion_ratio"]["value"]
        stem = Path(name).stem
        opts = None
        if prior != "none":  # the default ("auto") model choice, this walk left out
            opts = FitOptions(population_exclude=(stem,) if prior == "loo" else ())
        else:
            opts = FitOptions(population_prior=False)
        seen = set()
        for az in azimuths:
            truth = render_truth(t3, Camera(azimuth_deg=az, image_size=(640, 480)))
            pos = np.asarray(truth.positions, float)
            pos = pos + np.random.default_rng(int(az)).normal(scale=noise_px, size=pos.shape)
            obs = Trajectory(
                positions=pos, times=np.asarray(t3.times), fps=t3.fps, units="px", coords="image"
            )
            for known in known_modes:
                kw = {"azimuth_deg": az, "elevation_deg": 0.0} if known else {}
                if opts is not None:
                    kw["options"] = opts
                t0 = time.perf_counter()
                try:
                    res = fit(obs, **kw)
                except GaitfitError as e:
                    rows.append((stem, az, "given" if known else "fitted", f"error: {e}"))
                    continue
                dt = time.perf_counter() - t0
                first = known not in seen
                seen.add(known)
                cm = res.indices["cm"]
                tr = res.indices["torsion_ratio"]
                raw = res.extra.get("withheld", {}).get("torsion_ratio")
                note = ""
                if tr.get("value") is None and raw is not None and raw.get("value") is not None:
                    note = f" [withheld: {raw['value']:.3f} ± {raw['stderr']:.3f}]"
                    tr_err = ""
                elif tr.get("value") is None:
                    tr_err = ""
                else:
                    tr_err = f"{100 * (tr['value'] / ref_tr - 1):+.0f} %"
                rows.append(
                    (
                        stem,
                        f"{az:g}",
                        "given" if known else "fitted",
                        f"{ref_cm:.3f}",
                        "withheld"
                        if cm.get("value") is None
                        else f"{cm['value']:.3f} ± {cm['stderr']:.3f}",
                        "" if cm.get("value") is None else f"{cm['value'] - ref_cm:+.3f}",
                        f"{ref_tr:.3f}",
                        (
                            "withheld"
                            if tr.get("value") is None
                            else f"{tr['value']:.3f} ± {tr['stderr']:.3f}"
                        )
                        + note,
                        tr_err,
                        f"{res.extra['azimuth_deg']:.1f}",
                        f"{dt:.1f}s, {res.iterations} steps" + (" (compile)" if first else ""),
                    )
                )
                print("| " + " | ".join(str(c) for c in rows[-1]) + " |", flush=True)
    return rows


def main(argv=None):
    runtime.configure()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="mode", required=True)
    j = sub.add_parser("joints")
    j.add_argument("--patterns", nargs="+", default=["1.10-4.00", "0.98-0.25", "1.04-1.00"])
    j.add_argument("--azimuths", nargs="+", type=float, default=list(range(0, 181, 15)))
    j.add_argument("--noise", type=float, default=0.5, help="pixel noise SD (110 px/torso)")
    j.add_argument("--cycles", type=float, default=3.0)
    j.add_argument("--known", action="store_true", help="give the camera to the fit")
    v = sub.add_parser("video")
    v.add_argument("paths", nargs="+")
    v.add_argument("--azimuths", nargs="+", type=float, default=[0, 30, 45, 60, 90])
    v.add_argument("--noise", nargs="+", type=float, default=[0.0, 3.0])
    v.add_argument("--occlusion", nargs="+", default=["none", "depth"])
    v.add_argument("--known", nargs="+", default=["fitted", "given"])
    v.add_argument("--stride", type=int, default=1, help="every n-th frame (4: 120 Hz -> 30 fps)")
    v.add_argument("--prior", choices=["loo", "all"], default="loo")
    lb = sub.add_parser("labels")
    lb.add_argument("--templates", choices=["loo", "shipped", "thesis"], default="loo")
    lb.add_argument("--azimuths", nargs="+", type=float, default=[30, 45, 60])
    lb.add_argument("--occlusion", nargs="+", default=["none", "depth"])
    lb.add_argument("--noise", type=float, default=3.0)
    lb.add_argument("--data", type=Path, default=None, help="folder of the CMU walks")
    c = sub.add_parser("cmu")
    c.add_argument("--walks", nargs="+", default=None, help="default: the prior's walks")
    c.add_argument("--azimuths", nargs="+", type=float, default=[0, 30, 45, 60, 90])
    c.add_argument("--noise", type=float, default=0.5)
    c.add_argument("--prior", choices=["loo", "all", "none"], default="loo")
    c.add_argument("--known", nargs="+", default=["given", "fitted"])
    a = ap.parse_args(argv)
    if a.mode == "cmu":
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from make_population_prior import WALKS

        print(
            "| walk | azimuth | view | Cm 3D | Cm 2D | ΔCm | torsion 3D | torsion 2D | error "
            "| fitted azimuth | fit time, LM steps |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        sweep_cmu(
            a.walks or list(WALKS), a.azimuths, a.noise, a.prior, [k == "given" for k in a.known]
        )
        return
    if a.mode == "labels":
        print(
            "| walk | fps | occlusion | azimuth | right | mirrored | legs NaN | fitted az | l/r |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        validate_labels(a.templates, a.azimuths, a.occlusion, a.noise, a.data)
    elif a.mode == "joints":
        print("| pattern | azimuth | torsion ratio | Cm | fitted azimuth | time, view |")
        print("|---|---|---|---|---|---|")
        sweep_joints(a.patterns, a.azimuths, a.noise, a.cycles, a.known)
    else:
        print(
            "| file | azimuth | occlusion | noise | view | Cm 3D | Cm video | torsion 3D "
            "| torsion video | error | ΔCm | fitted azimuth | 2D model | time |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        validate_video(
            a.paths,
            a.azimuths,
            a.noise,
            a.occlusion,
            [k == "given" for k in a.known],
            stride=a.stride,
            loo=a.prior == "loo",
        )


if __name__ == "__main__":
    main()
