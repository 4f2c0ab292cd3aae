"""Actor rendering benchmark: frames per second of every actor at 640 x 480, one core.

    python benchmarks/actors.py            # 36-frame loop, best of 3
    python benchmarks/actors.py --quick    # 12 frames, best of 1

Rendering (skinning + z-buffered Lambert rasteriser, :func:`gaitfit.stimuli.render_actor`)
is numpy only; the script pins BLAS/OpenMP to one thread before numpy is imported.  The
walker is synthesized once outside the timing (a :class:`gaitfit.stimuli.Rig` is passed),
so the numbers are the render cost alone.  The machine is shared: the best of the repeats
is reported, and the load average beside it.

Prints a table on stderr and one JSON line on stdout:
``{"benchmark": "actors", "size": [640, 480], "frames": N, "fps": {actor: f/s}, ...}``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from gaitfit import runtime  # noqa: E402
from gaitfit.model.patterns import pattern  # noqa: E402
from gaitfit.stimuli import ACTORS, render_actor, rig_from  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--size", default="640x480")
    args = ap.parse_args()
    runtime.enable_float64()
    w, h = (int(v) for v in args.size.split("x"))
    n, reps = (12, 1) if args.quick else (36, 3)
    rig = rig_from(pattern("1.10-4.00"), times=np.arange(n) / 30.0)
    fps, ms = {}, {}
    for actor in ACTORS:
        render_actor(rig, actor=actor, size=(w, h))  # warm (mesh build, caches)
        best = float("inf")
        for _ in range(reps):
            t0 = time.perf_counter()
            render_actor(rig, actor=actor, size=(w, h))
            best = min(best, time.perf_counter() - t0)
        fps[actor] = round(n / best, 1)
        ms[actor] = round(1000 * best / n, 2)
        print(f"{actor:8s} {ms[actor]:7.2f} ms/frame  {fps[actor]:7.1f} frames/s", file=sys.stderr)
    out = {"benchmark": "actors", "size": [w, h], "frames": n, "repeats": reps,
           "fps": fps, "ms_per_frame": ms, "min_fps": min(fps.values()),
           "threads": 1, "loadavg_1min": os.getloadavg()[0]}  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
