"""Video end to end (decode, track, fit) on one core: seconds per 100 frames (issue 14:
at most 1 s per 100 frames after compilation).

Videos (640x480, noise 3, depth occlusion, 30 fps) rendered by
``gaitfit.video.render.render_video``: the thesis walker 1.10-4.00 at 45 deg (3 cycles,
105 frames) and, when ``shared/data/external`` is there, the real CMU walk 16_58 at 45
deg (every 4th frame of 120 Hz: 86 frames); each as lossless FFV1 (``.mkv``, what
``gaitfit render`` writes: its decoder takes 0.5-0.6 s per 100 noisy frames on one core)
and as MPEG-4 part 2 (``.mp4``, ``mp4v``: lossy, as a camera's file is; 0.03 s).  The process is pinned to one core
(``os.sched_setaffinity``; XLA and OpenMP to one thread).  Per video: the first
``analyze_path`` (compilation, or loading the persistent compilation cache: reported
apart), then ``--repeat`` warm runs of each stage: decode alone
(``gaitfit.video.frames.read_frames``), track (``track_video_result``: decode, detect,
link, label), fit (``fit_input``'s fit of the tracked trajectory with the tracker's
azimuth hint) and the whole ``analyze_path``; medians, in seconds per 100 frames, wall
and CPU time of this process (the CPU time is less sensitive to a shared machine).

Run:  python benchmarks/end_to_end.py [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault(
    "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
)

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CMU = ROOT.parent / "shared" / "data" / "external" / "cmu-mocap"
if not CMU.is_dir():  # a worktree beside the main checkout
    CMU = Path("/work/shared/data/external/cmu-mocap")


def _videos(tmp: Path):
    from gaitfit import io as gio
    from gaitfit.core.trajectory import Trajectory
    from gaitfit.model.camera import Camera
    from gaitfit.model.patterns import pattern
    from gaitfit.model.walker import synthesize
    from gaitfit.video.render import render_video

    cam = Camera(azimuth_deg=45, image_size=(640, 480))
    out = {}
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=3)
    out["thesis 1.10-4.00, 45 deg"] = tr
    if (CMU / "16_58.bvh").is_file():
        raw = gio.read_trajectory(CMU / "16_58.bvh")
        out["CMU 16_58, 45 deg"] = Trajectory.from_array(
            np.asarray(raw.canonical().positions)[::4], fps=raw.fps / 4, units=raw.units
        )
    vids = {}
    for i, (name, t) in enumerate(out.items()):
        # lossless FFV1 (what gaitfit render writes), and the same frames as MPEG-4 part 2
        # (mp4v, lossy, as a camera's file is compressed): the decoder's share differs 10x
        for suffix, label in ((".mkv", ""), (".mp4", ", mp4v")):
            v = tmp / f"walk{i}{suffix}"
            render_video(t, cam, v, noise=3.0, seed=0, occlusion="depth")
            vids[name + label] = (v, t.n_frames)
    return vids


def _median_time(fn, repeat, cpu=None):
    """Median wall seconds of ``repeat`` calls (and their CPU seconds into ``cpu``)."""
    ts, cs = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    if cpu is not None:
        cpu.append(float(np.median(cs)))
    return float(np.median(ts)), out


def bench(repeat: int) -> dict:
    from gaitfit import runtime
    from gaitfit.app.analyze import analyze_path
    from gaitfit.fitting import fit
    from gaitfit.video.frames import read_frames
    from gaitfit.video.track import track_video_result

    runtime.configure()
    res = {}
    with tempfile.TemporaryDirectory() as d:
        for name, (vid, n) in _videos(Path(d)).items():
            t0 = time.perf_counter()
            analyze_path(vid)
            first = time.perf_counter() - t0
            cpu = []
            t_dec, _ = _median_time(lambda vid=vid: sum(1 for _ in read_frames(vid)), repeat, cpu)
            t_trk, tres = _median_time(lambda vid=vid: track_video_result(vid), repeat, cpu)
            hint = float(tres.azimuth_deg)
            t_fit, _ = _median_time(
                lambda tres=tres, hint=hint: fit(tres.trajectory, azimuth_hint=hint), repeat, cpu
            )
            t_all, r = _median_time(lambda vid=vid: analyze_path(vid), repeat, cpu)
            per = 100.0 / n
            res[name] = dict(
                frames=n,
                first_call_s=first,
                compile_s=max(first - t_all, 0.0),
                decode_s_per_100=t_dec * per,
                track_s_per_100=t_trk * per,
                fit_s_per_100=t_fit * per,
                end_to_end_s_per_100=t_all * per,
                track_frames_per_s=n / t_trk,
                cpu_s_per_100=dict(
                    zip(
                        ("decode", "track", "fit", "end_to_end"),
                        np.multiply(cpu, per).tolist(),
                        strict=True,
                    )
                ),
                converged=bool(r["fit"]["converged"]),
            )
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="warm runs per stage (median)")
    ap.add_argument("--json", action="store_true", help="print only the JSON summary")
    a = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    res = bench(max(1, a.repeat))
    summary = dict(
        one_core=True, load_average=list(os.getloadavg()), target_s_per_100=1.0, videos=res
    )
    if not a.json:
        print("== video end to end, one core, seconds per 100 frames (warm, median)")
        print(
            f"{'video':34s} {'frames':>6s} {'decode':>7s} {'track':>7s} {'fit':>7s} "
            f"{'total':>7s} {'compile s':>9s}"
        )
        for name, r in res.items():
            print(
                f"{name:34s} {r['frames']:6d} {r['decode_s_per_100']:7.3f} "
                f"{r['track_s_per_100']:7.3f} {r['fit_s_per_100']:7.3f} "
                f"{r['end_to_end_s_per_100']:7.3f} {r['compile_s']:9.1f}"
            )
            c = r["cpu_s_per_100"]
            print(
                f"{'  (CPU time of this process)':34s} {'':6s} {c['decode']:7.3f} "
                f"{c['track']:7.3f} {c['fit']:7.3f} {c['end_to_end']:7.3f}"
            )
        print("(track includes decode; total = analyze_path: decode + track + fit; target <= 1)")
    print(json.dumps(summary))


if __name__ == "__main__":
    sys.exit(main())
