"""Cold and warm start of ``gaitfit analyze`` on one bundled file (issue 4: cold <= 10 s,
faster on the second run through the persistent compilation cache).

    python benchmarks/cold_start.py --json            # a CSV trajectory
    python benchmarks/cold_start.py --video --json    # a bundled 45 deg video

Each run is a fresh process (``python -m gaitfit analyze FILE``) with its own empty
cache directory (``GAITFIT_CACHE_DIR``): run 1 compiles everything and fills the cache,
run 2 reads it.  As a same-run baseline, ``python -c "import gaitfit.app.cli"`` times the
imports alone.  Reported: wall seconds of each run, the import time, the run-2 / run-1
ratio, and the load average (the machine may be shared: compare runs of one call).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _timed(cmd, env):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"cold_start: {' '.join(cmd)} failed ({p.returncode}): {p.stderr[-400:]}")
    return dt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--video", action="store_true", help="analyse a bundled video")
    ap.add_argument("--runs", type=int, default=3, help="runs on the warm cache")
    ap.add_argument("--json", action="store_true", help="also print the timings as JSON")
    a = ap.parse_args(argv)
    if a.video:
        target = sorted((ROOT / "data" / "synthetic" / "videos").glob("*.mkv"))[0]
    else:
        target = ROOT / "data" / "synthetic" / "0.98-4.00.csv"
    rel = str(target.relative_to(ROOT))
    load0 = list(os.getloadavg())
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "GAITFIT_CACHE_DIR": cache}
        t_import = min(
            _timed([sys.executable, "-c", "import gaitfit.app.cli"], env) for _ in range(2)
        )
        cmd = [sys.executable, "-m", "gaitfit", "analyze", rel]
        cold = _timed(cmd, env)
        warm = [_timed(cmd, env) for _ in range(a.runs)]
    out = {
        "input": rel,
        "import_s": t_import,
        "cold_s": cold,
        "warm_s": min(warm),
        "warm_runs_s": warm,
        "warm_over_cold": min(warm) / cold,
        "target_cold_s": 10.0,
        "cold_met": cold <= 10.0,
        "load_avg_start": load0,
        "load_avg_end": list(os.getloadavg()),
        "cpu_count": os.cpu_count(),
    }
    print(
        f"{rel}: imports {t_import:.2f} s | cold {cold:.2f} s | warm cache {min(warm):.2f} s "
        f"({out['warm_over_cold']:.2f} x cold) | load {load0[0]:.2f}",
        file=sys.stderr,
    )
    if a.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
