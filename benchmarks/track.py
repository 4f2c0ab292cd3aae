"""Tracking benchmark: gaitfit.video.track vs trackpy and cv2, same frames, same run.

1. Detection on 640x480 frames of 13 Gaussian dots (sigma 2 px; the setting of
   shared/anchors/detect_bench.py): RMS radial error (Hungarian match, 3 px gate) and
   ms/frame of gaitfit.video.track.detect, trackpy.locate (numba engine) and
   cv2.SimpleBlobDetector, with the Cramer-Rao bound; ratios.
2. A 1000-frame walker (45 deg, Cutting occlusion schedule): our tracklets and labelled
   tracks vs trackpy.link (search_range 45, memory 5) on the same detections; label
   accuracy (visible within 1 px, hidden NaN) and identity swaps.
3. Throughput of all of track (decode a lossless FFV1 video, detect, link, label) in
   frames/s on one core (median of ``--repeat`` runs), vs trackpy locate + link on the
   same frames (decode excluded for trackpy); the ratio is ours / trackpy's.

Run:  OMP_NUM_THREADS=1 python benchmarks/track.py [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402

from gaitfit.model.camera import Camera  # noqa: E402
from gaitfit.model.patterns import pattern  # noqa: E402
from gaitfit.model.walker import synthesize  # noqa: E402
from gaitfit.video.render import render_truth, render_video  # noqa: E402
from gaitfit.video.track import detect, read_frames, track_frames  # noqa: E402

warnings.filterwarnings("ignore")
cv2.setNumThreads(1)
H, W, NDOT, SIG = 480, 640, 13, 2.0


def make_frame(rng, amp, sd, bg=10.0):
    """As shared/anchors/detect_bench.py: returns uint8 frame, centres ``[x, y]``."""
    pts = []
    while len(pts) < NDOT:
        p = rng.uniform([20, 20], [W - 20, H - 20])
        if all(np.hypot(*(p - q)) > 25 for q in pts):
            pts.append(p)
    pts = np.array(pts)
    yy, xx = np.mgrid[0:H, 0:W]
    img = np.full((H, W), bg)
    for x, y in pts:
        x0, x1, y0, y1 = int(x) - 10, int(x) + 11, int(y) - 10, int(y) + 11
        img[y0:y1, x0:x1] += amp * np.exp(
            -((yy[y0:y1, x0:x1] - y) ** 2 + (xx[y0:y1, x0:x1] - x) ** 2) / (2 * SIG**2)
        )
    img += rng.normal(0, sd, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8), pts


def match(est, true, gate=3.0):
    if len(est) == 0:
        return np.zeros(0), len(true), 0
    d = np.linalg.norm(est[:, None, :] - true[None, :, :], axis=2)
    r, c = linear_sum_assignment(d)
    ok = d[r, c] < gate
    return d[r, c][ok], int(len(true) - ok.sum()), int(len(est) - ok.sum())


def bench_detectors(nframes):
    import trackpy as tp

    tp.quiet()
    rng = np.random.default_rng(0)
    out = {}
    for cond, amp, sd in [("clean", 200, 5), ("noisy", 100, 10), ("noise-free", 200, 0)]:
        frames = [make_frame(rng, amp, sd) for _ in range(nframes)]
        crb = sd / amp * np.sqrt(2 / np.pi) * np.sqrt(2)
        thr = 10 + 5 * max(sd, 1)
        p = cv2.SimpleBlobDetector_Params()
        p.filterByColor, p.blobColor = True, 255
        p.minThreshold, p.maxThreshold, p.thresholdStep = thr, 250, 10
        p.filterByArea, p.minArea, p.maxArea = True, 4, 500
        p.filterByCircularity = p.filterByConvexity = p.filterByInertia = False
        p.minDistBetweenBlobs = 5
        sbd = cv2.SimpleBlobDetector_create(p)
        mm = 0.3 * 2 * np.pi * SIG**2 * amp
        dets = {
            "gaitfit.video.track.detect": lambda im: detect(im),
            "trackpy.locate (numba)": lambda im, mm=mm: tp.locate(
                im, diameter=9, minmass=mm, separation=9, engine="numba"
            )[["x", "y"]].to_numpy(),
            "cv2.SimpleBlobDetector": lambda im, sbd=sbd: np.array(
                [k.pt for k in sbd.detect(im)]
            ).reshape(-1, 2),
        }
        res = {}
        for name, fn in dets.items():
            fn(frames[0][0])
            ts, errs, miss, fp = [], [], 0, 0
            for img, pts in frames:
                t0 = time.perf_counter()
                est = fn(img)
                ts.append(time.perf_counter() - t0)
                e, m, f = match(est, pts)
                errs.append(e)
                miss += m
                fp += f
            e = np.concatenate(errs)
            res[name] = dict(
                ms=1e3 * float(np.median(ts)),
                rms=float(np.sqrt(np.mean(e**2))),
                miss=miss / len(frames),
                fp=fp / len(frames),
            )
        out[cond] = dict(crb_radial=float(crb), detectors=res)
    return out


def score(P, truth, tol=1.0):
    V, G = truth.visible, truth.positions
    have = np.isfinite(P[..., 0])
    err = np.linalg.norm(P - G, axis=-1)
    good = have & (err < tol)
    swaps = 0
    for j in range(13):
        d = np.where(V, np.linalg.norm(P[:, j, None, :] - G, axis=-1), np.inf)
        ok = have[:, j] & (d.min(axis=1) < tol)
        swaps += int((np.diff(np.argmin(d, axis=1)[ok]) != 0).sum())
    return float(np.where(V, good, ~have).mean()), swaps


def bench_walker(nframes, repeat=3):
    import pandas as pd
    import trackpy as tp

    tp.quiet()
    params = pattern("1.10-4.00")
    tr = synthesize(params, times=np.arange(nframes) / 30.0)
    cam = Camera(azimuth_deg=45, scale=100, image_size=(W, H))
    truth = render_truth(tr, cam, occlusion="cutting")
    tmp = Path(tempfile.mkdtemp())
    vid = tmp / "walker.mkv"
    render_video(tr, cam, vid, fps=30, occlusion="cutting")
    frames = list(read_frames(vid))

    # ours: the whole of track (decode, detect, link, label), one core; median of
    # ``repeat`` runs (the first one included: nothing is compiled or cached across runs
    # but the imports)
    runs, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = track_frames(read_frames(vid), 30.0, progress=False)
        runs.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    t_ours = float(np.median(runs))
    t0 = time.perf_counter()
    for _ in read_frames(vid):
        pass
    t_decode = time.perf_counter() - t0
    acc, swaps = score(np.asarray(res.trajectory.positions), truth)

    # trackpy.link on our detections
    rows = [(t, d[1], d[0]) for t, D in enumerate(res.detections) for d in D]
    df = pd.DataFrame(rows, columns=["frame", "y", "x"])
    t0 = time.perf_counter()
    linked = tp.link(df, search_range=45, memory=5)
    t_link = time.perf_counter() - t0
    # purity of trackpy tracks against truth
    G, V = truth.positions, truth.visible
    truth_id = []
    for fr, x, y in zip(linked["frame"], linked["x"], linked["y"], strict=True):
        d = np.where(V[fr], np.linalg.norm(G[fr] - [x, y], axis=1), np.inf)
        truth_id.append(int(np.argmin(d)) if d.min() < 1 else -1)
    linked["truth"] = truth_id
    pure = linked.groupby("particle")["truth"].agg(lambda s: s.value_counts().iloc[0]).sum()
    tp_switches = 0
    for _, g in linked.sort_values("frame").groupby("particle"):
        s = g["truth"].to_numpy()
        s = s[s >= 0]
        tp_switches += int((np.diff(s) != 0).sum())

    # trackpy locate + link on the same frames (decode excluded)
    mm = 0.3 * 2 * np.pi * SIG**2 * 200
    t0, c0 = time.perf_counter(), time.process_time()
    feats = tp.batch(
        frames, diameter=9, minmass=mm, separation=5, engine="numba", processes=1
    )  # in this process: one core, and its CPU time counted
    tp.link(feats, search_range=45, memory=5)
    t_tp = time.perf_counter() - t0
    c_tp = time.process_time() - c0
    n = len(frames)
    return dict(
        frames=n,
        ours=dict(
            tracklets=res.n_tracklets,
            tracks_after_labelling=res.n_tracks,
            label_accuracy=acc,
            identity_swaps=swaps,
            fps_track=n / t_ours,
            fps_track_runs=[n / r for r in runs],
            fps_track_cpu=n / float(np.median(cpu)),
            fps_decode_only=n / t_decode,
        ),
        trackpy_link=dict(
            tracks=int(linked["particle"].nunique()),
            purity=float(pure / len(linked)),
            identity_switches=tp_switches,
            link_ms=1e3 * t_link,
        ),
        trackpy_locate_link_fps=n / t_tp,
        trackpy_locate_link_fps_cpu=n / c_tp,
        speed_ratio_vs_trackpy=(n / t_ours) / (n / t_tp),
        speed_ratio_vs_trackpy_cpu=float(c_tp / np.median(cpu)),
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 detection frames, 300-frame walker")
    ap.add_argument("--json", action="store_true", help="print only the JSON summary")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of our track (median)")
    a = ap.parse_args(argv)
    nd, nw = (20, 300) if a.quick else (40, 1000)
    det = bench_detectors(nd)
    walk = bench_walker(nw, max(1, a.repeat))
    summary = dict(detection=det, walker=walk)
    if a.json:
        print(json.dumps(summary, indent=2))
        return
    print(f"== detection, {nd} frames 640x480, 13 dots sigma 2 (one core)")
    print(
        f"{'condition':11s} {'detector':26s} {'ms/frame':>8s} {'RMS px':>7s} {'/CRB':>6s} "
        f"{'miss/f':>6s} {'FP/f':>5s}"
    )
    for cond, r in det.items():
        for name, d in r["detectors"].items():
            ratio = d["rms"] / r["crb_radial"] if r["crb_radial"] > 0 else float("nan")
            print(
                f"{cond:11s} {name:26s} {d['ms']:8.2f} {d['rms']:7.3f} {ratio:6.2f} "
                f"{d['miss']:6.2f} {d['fp']:5.2f}"
            )
        ours = r["detectors"]["gaitfit.video.track.detect"]
        for other in ("trackpy.locate (numba)", "cv2.SimpleBlobDetector"):
            o = r["detectors"][other]
            print(
                f"{'':11s}   vs {other}: RMS ratio {ours['rms'] / max(o['rms'], 1e-12):.2f}, "
                f"speed ratio {o['ms'] / ours['ms']:.2f}x"
            )
    w = walk
    print(f"\n== walker, {w['frames']} frames, 45 deg, Cutting occlusion schedule")
    o = w["ours"]
    print(
        f"gaitfit: {o['tracklets']} tracklets -> {o['tracks_after_labelling']} tracks, "
        f"label accuracy {o['label_accuracy']:.4f}, identity swaps {o['identity_swaps']}"
    )
    t = w["trackpy_link"]
    print(
        f"trackpy.link (sr 45, memory 5) on the same detections: {t['tracks']} tracks, "
        f"purity {t['purity']:.4f}, identity switches {t['identity_switches']}, "
        f"{t['link_ms']:.0f} ms"
    )
    print(
        f"throughput, one core: gaitfit track (decode+detect+link+label) {o['fps_track']:.0f} "
        f"frames/s (median of {len(o['fps_track_runs'])}; target >= 300) "
        f"(decode alone {o['fps_decode_only']:.0f}); trackpy locate+link "
        f"{w['trackpy_locate_link_fps']:.0f} frames/s; ratio {w['speed_ratio_vs_trackpy']:.1f}x"
    )
    print(
        f"  by CPU time of this process (less sensitive to a shared machine): gaitfit "
        f"{o['fps_track_cpu']:.0f} frames/s, trackpy {w['trackpy_locate_link_fps_cpu']:.0f}"
        f" frames/s, ratio {w['speed_ratio_vs_trackpy_cpu']:.1f}x"
    )
    print("\n" + json.dumps(summary))


if __name__ == "__main__":
    sys.exit(main())
