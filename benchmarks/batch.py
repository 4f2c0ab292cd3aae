"""Benchmark ``gaitfit batch``: throughput on 1 and on 2 Dask workers, and their ratio.

    python benchmarks/batch.py                # 200 files
    python benchmarks/batch.py --quick --json -

Makes N short synthesized walkers (2 gait cycles, 30 fps, the nine Table 4 patterns in
turn), measures the cold JAX/XLA compile of one fit separately (a fresh process with an
empty persistent cache, which also warms that cache), then for each worker count starts a
``LocalCluster`` (spawned processes, one thread, XLA capped to one thread, as
``gaitfit batch`` does), warms every worker with one fit, and times ``run_batch`` over all
files (results appended to a JSONL file as in real use).  Target: 2 workers >= 1.6 x 1.
"""

from __future__ import annotations

import argparse
import contextlib
import io as _io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["main"]

PATTERNS = [
    "1.04-1.00",
    "1.10-4.00",
    "0.98-0.25",
    "1.04-4.00",
    "1.04-0.25",
    "1.10-1.00",
    "0.98-1.00",
    "1.10-0.25",
    "0.98-4.00",
]

_COMPILE_PROBE = """
import json, sys, time
t0 = time.perf_counter()
from gaitfit.app.batch import analyze_one
t1 = time.perf_counter()
r = analyze_one(sys.argv[1]); t2 = time.perf_counter()
assert "error" not in r, r
analyze_one(sys.argv[2]); t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_fit_s": t2 - t1, "warm_fit_s": t3 - t2}))
"""


def _make_files(folder: Path, n: int) -> list[str]:
    from gaitfit import io
    from gaitfit.model.patterns import pattern
    from gaitfit.model.walker import synthesize

    folder.mkdir(parents=True, exist_ok=True)
    trajs = {p: synthesize(pattern(p), fps=30.0, cycles=2.0) for p in PATTERNS}
    files = []
    for i in range(n):
        p = PATTERNS[i % len(PATTERNS)]
        f = folder / f"w{i:04d}_{p}.csv"
        if not f.exists():
            io.write_trajectory(f, trajs[p])
        files.append(str(f))
    return files


def _compile_time(files: list[str], env: dict) -> dict:
    """Cold compile in a fresh process (empty cache): first fit minus a warm fit."""
    res = subprocess.run(
        [sys.executable, "-c", _COMPILE_PROBE, files[0], files[1]],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    t = json.loads(res.stdout.strip().splitlines()[-1])
    t["compile_s"] = t["first_fit_s"] - t["warm_fit_s"]
    return t


def _warm(files: list[str]) -> None:
    """On a worker: one fit of each pattern, so the timed batch traces nothing."""
    from gaitfit.app.batch import analyze_one

    for f in files:
        analyze_one(f)


def _cpu() -> float:
    """On a worker: CPU seconds used by its process so far (all threads)."""
    return time.process_time()


def _run(files: list[str], n_workers: int, out: Path) -> dict:
    """Start a LocalCluster, warm its workers, time run_batch over ``files``."""
    from gaitfit.app.batch import dask_client, run_batch

    t0 = time.perf_counter()
    with dask_client(None, n_workers, n_workers) as client:
        client.wait_for_workers(n_workers, timeout=120)
        t1 = time.perf_counter()
        client.run(_warm, files[: len(PATTERNS)])  # every worker: load code, trace shapes
        t2 = time.perf_counter()
        address = client.scheduler.address
        cpu0 = client.run(_cpu)
        t2 = time.perf_counter()
        with contextlib.redirect_stdout(_io.StringIO()):
            rc = run_batch(files, out=out, scheduler=address)
        t3 = time.perf_counter()
        cpu = sum(client.run(_cpu).values()) - sum(cpu0.values())
    lines = [json.loads(s) for s in out.read_text().splitlines()]
    failed = sum(1 for r in lines if r.get("error"))
    if rc != 0 or len(lines) != len(files) or failed:
        raise RuntimeError(f"{failed} of {len(files)} fits failed on {n_workers} workers")
    return {
        "workers": n_workers,
        "files": len(files),
        "startup_s": t1 - t0,
        "warmup_s": t2 - t1,
        "batch_s": t3 - t2,
        "fits_per_s": len(files) / (t3 - t2),
        "worker_cpu_s_per_fit": cpu / len(files),
        # share of its cores the workers got: < 1 when other processes compete
        "core_share": cpu / ((t3 - t2) * n_workers),
    }


def main(argv=None) -> int:
    """Run the benchmark; prints a table (and JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", type=int, default=200)
    ap.add_argument("--quick", action="store_true", help="40 files")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--json", default=None, metavar="FILE|-")
    ap.add_argument("--dir", default=None, help="work folder (default: a temporary one)")
    args = ap.parse_args(argv)
    n = 40 if args.quick else args.files
    counts = [int(c) for c in args.workers.split(",")]

    with contextlib.ExitStack() as stack:
        work = Path(args.dir or stack.enter_context(tempfile.TemporaryDirectory()))
        cache = work / f"jax-cache-{os.getpid()}"  # fresh: the compile time is cold
        os.environ["GAITFIT_CACHE_DIR"] = str(cache)
        from gaitfit.app.batch import worker_env

        env = {**os.environ, **worker_env()}
        t = time.perf_counter()
        files = _make_files(work / "inputs", n)
        gen_s = time.perf_counter() - t
        print(f"{n} files ({gen_s:.1f} s to make); cold compile probe ...", file=sys.stderr)
        comp = _compile_time(files, env)
        runs = []
        for w in counts:
            print(f"{w} worker(s) ...", file=sys.stderr)
            runs.append(_run(files, w, work / f"out-{w}-{os.getpid()}.jsonl"))
    base = runs[0]["fits_per_s"]
    for r in runs:
        r["speedup"] = r["fits_per_s"] / base
    summary = {
        "files": n,
        "cores": len(os.sched_getaffinity(0)),
        "load_avg_1min": os.getloadavg()[0],
        "compile": comp,
        "runs": runs,
        "ratio": runs[-1]["fits_per_s"] / base if len(runs) > 1 else None,
        "target_ratio": 1.6,
    }
    print(
        f"compile (cold, one process): {comp['compile_s']:.1f} s; import {comp['import_s']:.1f}"
        f" s; warm fit {comp['warm_fit_s']:.2f} s"
    )
    print(f"load average (1 min) {summary['load_avg_1min']:.2f} on {summary['cores']} cores")
    print(
        f"{'workers':>7} {'startup s':>9} {'warmup s':>8} {'batch s':>8} {'fits/s':>7} "
        f"{'x':>5} {'cpu s/fit':>9} {'core share':>10}"
    )
    for r in runs:
        print(
            f"{r['workers']:7d} {r['startup_s']:9.1f} {r['warmup_s']:8.1f} {r['batch_s']:8.1f} "
            f"{r['fits_per_s']:7.2f} {r['speedup']:5.2f} {r['worker_cpu_s_per_fit']:9.2f} "
            f"{r['core_share']:10.2f}"
        )
    if args.json:
        text = json.dumps(summary, indent=2)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
