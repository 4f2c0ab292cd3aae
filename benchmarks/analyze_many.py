"""Benchmark ``gaitfit analyze`` of many CSV trials: the cost of one extra file.

    python benchmarks/analyze_many.py            # 40 trials, 2 timed repeats
    python benchmarks/analyze_many.py --files 20 --repeats 1

Writes N 3D CSV trials (the thesis's Table 4 patterns in turn, 3-4 gait cycles at
30 fps, so 105-140 frames, in mm, each in its own random orientation and offset with
0-3 mm of Gaussian noise: the shapes of real recordings, which fall into several padded
frame buckets) into a temporary folder, then runs ``python -m gaitfit analyze FILES
--json OUT`` in fresh processes on 1 file and on all N, each on a persistent compilation
cache warmed by a first run of both commands, and reports
``(t_N - t_1) / (N - 1)`` seconds per extra file (target <= 0.15 s).  Imports
(``python -c "import gaitfit.app.cli"``) and the cold compile (the 1-file run on an empty
cache minus the same run warm) are timed apart.  A last run of the N files with
``JAX_LOG_COMPILES=1`` counts XLA compilations: a batch that reuses its compiled fits
compiles no more for N files than for the few distinct padded shapes.  The summary is
JSON on the last stdout line.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's gaitfit, also for the trials
from gaitfit.model.patterns import PATTERNS  # noqa: E402  (the nine Table 4 patterns)

TARGET_S = 0.15


def make_trials(folder: Path, n: int, seed: int = 0) -> list[str]:
    """``n`` CSV trials of synthesized walkers (varied pattern, length, pose, noise)."""
    import numpy as np

    from gaitfit import io
    from gaitfit.model.patterns import pattern
    from gaitfit.model.walker import synthesize

    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for i in range(n):
        name = PATTERNS[i % len(PATTERNS)]
        cycles = (3.0, 3.5, 4.0)[i % 3]
        traj = synthesize(pattern(name, torso_length=500.0), fps=30.0, cycles=cycles, units="mm")
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q = q * np.sign(np.linalg.det(q))
        pos = traj.positions @ q.T + rng.uniform(-2000, 2000, 3)
        pos = pos + rng.normal(scale=rng.uniform(0.0, 3.0), size=pos.shape)
        f = folder / f"t{i:03d}_{name}.csv"
        io.write_trajectory(f, traj.with_positions(pos))
        files.append(str(f))
    return files


def _timed(cmd, env) -> tuple[float, float, str]:
    """Wall seconds, CPU seconds (user + system, the child's) and stderr of one run."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(
            f"analyze_many: {' '.join(cmd[:4])} ... failed ({p.returncode}): {p.stderr[-600:]}"
        )
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return dt, cpu, p.stderr


def main(argv=None) -> dict:
    """Run the benchmark; a table on stderr, the JSON summary as the last stdout line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=2, help="timed runs of each command (min)")
    ap.add_argument("--dir", default=None, help="work folder (default: a temporary one)")
    a = ap.parse_args(argv)
    if a.files < 2:
        sys.exit("analyze_many: --files must be at least 2")
    load0 = list(os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(a.dir or tmp)
        path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
        env = {**os.environ, "GAITFIT_CACHE_DIR": str(work / "jax-cache"), "PYTHONPATH": path}
        t = time.perf_counter()
        files = make_trials(work / "trials", a.files)
        gen_s = time.perf_counter() - t
        out = str(work / "out.json")
        base = [sys.executable, "-m", "gaitfit", "analyze"]
        one, many = base + files[:1] + ["--json", out], base + files + ["--json", out]
        t_import = min(_timed([sys.executable, "-c", "import gaitfit.app.cli"], env)[0]
                       for _ in range(2))  # fmt: skip
        print(f"{a.files} trials written ({gen_s:.1f} s); imports {t_import:.2f} s; cold run ...",
              file=sys.stderr)  # fmt: skip
        cold1 = _timed(one, env)[0]  # fills the cache (the 1-file, -O0 programs)
        coldn = _timed(many, env)[0]  # and the N-file programs (default XLA optimisation)
        runs1 = [_timed(one, env)[:2] for _ in range(a.repeats)]
        runsn = [_timed(many, env)[:2] for _ in range(a.repeats)]
        results = json.loads(Path(out).read_text())
        failed = [r["input"] for r in results if r.get("error")]
        log1 = _timed(one, {**env, "JAX_LOG_COMPILES": "1"})[2]
        logn = _timed(many, {**env, "JAX_LOG_COMPILES": "1"})[2]
    n_comp1 = len(re.findall(r"^.*Compiling ", log1, flags=re.M))
    n_compn = len(re.findall(r"^.*Compiling ", logn, flags=re.M))
    (t1, c1), (tn, cn) = min(runs1), min(runsn)
    per = (tn - t1) / (a.files - 1)
    per_cpu = (cn - c1) / (a.files - 1)
    summary = {
        "files": a.files,
        "import_s": t_import,
        "cold_1_file_s": cold1,
        "cold_n_files_s": coldn,
        "compile_1_file_s": cold1 - t1,
        "warm_1_file_s": t1,
        "warm_n_files_s": tn,
        "per_extra_file_s": per,
        "per_extra_file_cpu_s": per_cpu,
        "target_per_extra_file_s": TARGET_S,
        "met": per <= TARGET_S,
        "compiles_1_file": n_comp1,
        "compiles_n_files": n_compn,
        "failed": failed,
        "load_avg_start": load0,
        "load_avg_end": list(os.getloadavg()),
        "cpu_count": os.cpu_count(),
    }
    print(
        f"imports {t_import:.2f} s | cold: 1 file {cold1:.2f} s, {a.files} files {coldn:.2f} s | "
        f"warm cache: 1 file {t1:.2f} s, {a.files} files {tn:.2f} s | per extra file "
        f"{per:.3f} s (target {TARGET_S}), CPU {per_cpu:.3f} s | XLA compiles {n_comp1} / "
        f"{n_compn} | load {load0[0]:.2f}",
        file=sys.stderr,
    )
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
