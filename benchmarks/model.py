"""Forward-model benchmark: compile and warm time of :func:`gaitfit.model.walker.positions`.

    python benchmarks/model.py
    python benchmarks/model.py --quick --json

Measured in the same run (float64, CPU):

- one walker, 3 gait cycles at 60 fps, ``jax.jit(positions)``: compile (first call minus
  warm) and warm time (best of N);
- a batch of 1000 walkers (widths and rotation amplitudes perturbed, stacked with
  ``jax.tree.map(jnp.stack)``) through ``jax.jit(jax.vmap(positions))``, against a Python
  loop calling the jitted single-walker function 1000 times;
- ``jax.jit(jax.grad(loss))`` of a squared-error loss through the model w.r.t. the whole
  ``WalkerParams`` PyTree, and a vmapped batch of those gradients;
- the baseline a user would write without JAX's transformations: the eager model
  evaluated frame by frame in a Python loop (``positions_at_phase`` per frame, no jit).

The JSON object (``--json``) is the last line on stdout; the table goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from gaitfit.model.patterns import pattern
from gaitfit.model.walker import positions, positions_at_phase, sample_times


def _log(*a):
    print(*a, file=sys.stderr, flush=True)


def _timed(fn, n):
    t0 = time.perf_counter()
    jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    warm = min(ts)
    return max(first - warm, 0.0), warm


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and loop samples")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--walkers", type=int, default=1000)
    a = ap.parse_args(argv)
    reps = 5 if a.quick else 20
    nb = a.walkers
    p = pattern("1.10-4.00")
    times = jnp.asarray(sample_times(p, fps=60.0, cycles=3.0))
    nt = int(times.shape[0])
    out = {
        "frames": nt,
        "walkers": nb,
        "jax_version": jax.__version__,
        "cpu_count": os.cpu_count(),
        "load_avg_start": list(os.getloadavg()),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }

    # one walker
    pos_j = jax.jit(positions)
    c, w = _timed(lambda: pos_j(p, times), reps)
    out.update(single_compile_s=c, single_warm_s=w)

    # batch of walkers
    rng = np.random.default_rng(0)
    walkers = []
    for _ in range(nb):
        f = rng.normal(size=4)
        walkers.append(
            p.replace(
                shoulder_width=float(p.shoulder_width) * (1 + 0.05 * f[0]),
                hip_width=float(p.hip_width) * (1 + 0.05 * f[1]),
                shoulder_rotation_deg=np.asarray(p.shoulder_rotation_deg) * (1 + 0.1 * f[2]),
                hip_rotation_deg=np.asarray(p.hip_rotation_deg) * (1 + 0.1 * f[3]),
            )
        )
    P = jax.tree.map(lambda *x: jnp.stack(x), *walkers)
    pos_b = jax.jit(jax.vmap(positions, in_axes=(0, None)))
    c, w = _timed(lambda: pos_b(P, times), max(2, reps // 2))
    out.update(batch_compile_s=c, batch_warm_s=w)
    y_b = pos_b(P, times)
    k = min(nb, 100 if a.quick else nb)
    jax.block_until_ready(pos_j(walkers[0], times))  # the perturbed leaves' signature
    t0 = time.perf_counter()
    for i in range(k):
        jax.block_until_ready(pos_j(walkers[i], times))
    out["loop_of_jit_s"] = (time.perf_counter() - t0) * nb / k
    out["loop_of_jit_measured_on"] = k
    err = float(jnp.max(jnp.abs(pos_j(walkers[7], times) - y_b[7])))
    out["batch_vs_single_max_abs_diff"] = err

    # gradient of a loss through the model
    target = pos_j(p.replace(hip_width=float(p.hip_width) * 1.05), times)

    def loss(prm, tgt):
        return jnp.mean((positions(prm, times) - tgt) ** 2)

    g_j = jax.jit(jax.grad(loss))
    c, w = _timed(lambda: g_j(p, target), reps)
    out.update(grad_compile_s=c, grad_warm_s=w)
    g_b = jax.jit(jax.vmap(jax.grad(loss), in_axes=(0, None)))
    c, w = _timed(lambda: g_b(P, target), max(2, reps // 2))
    out.update(grad_batch_compile_s=c, grad_batch_warm_s=w)

    # eager per-frame Python loop (the same model, no jit / vmap)
    phis = np.asarray(p.phase + times / p.period_s)
    m = min(nt, 30 if a.quick else nt)
    positions_at_phase(p, phis[0]).block_until_ready()
    t0 = time.perf_counter()
    frames = [np.asarray(positions_at_phase(p, ph)) for ph in phis[:m]]
    out["eager_loop_s"] = (time.perf_counter() - t0) * nt / m
    out["eager_loop_measured_frames"] = m
    out["eager_vs_jit_max_abs_diff"] = float(
        np.max(np.abs(np.stack(frames) - np.asarray(pos_j(p, times))[:m]))
    )

    out["speedup_jit_vs_eager_loop"] = out["eager_loop_s"] / out["single_warm_s"]
    out["speedup_vmap_vs_loop_of_jit"] = out["loop_of_jit_s"] / out["batch_warm_s"]
    out["batch_walker_frames_per_s"] = nb * nt / out["batch_warm_s"]
    out["load_avg_end"] = list(os.getloadavg())

    _log(f"model benchmark: {nt} frames (3 cycles at 60 fps), batch of {nb} walkers")
    rows = [
        ("jit(positions), 1 walker", out["single_compile_s"], out["single_warm_s"]),
        (f"jit(vmap(positions)), {nb} walkers", out["batch_compile_s"], out["batch_warm_s"]),
        (f"python loop of jit, {nb} walkers", None, out["loop_of_jit_s"]),
        ("jit(grad(loss)), 1 walker", out["grad_compile_s"], out["grad_warm_s"]),
        (f"jit(vmap(grad(loss))), {nb}", out["grad_batch_compile_s"], out["grad_batch_warm_s"]),
        ("eager per-frame loop, 1 walker", None, out["eager_loop_s"]),
    ]
    _log(f"{'':40s} {'compile s':>10s} {'warm ms':>10s}")
    for name, c, w in rows:
        _log(f"{name:40s} {'-' if c is None else f'{c:.2f}':>10s} {w * 1e3:10.3f}")
    _log(
        f"jit vs eager loop: {out['speedup_jit_vs_eager_loop']:.0f}x; vmap vs loop of jit: "
        f"{out['speedup_vmap_vs_loop_of_jit']:.1f}x"
    )
    if a.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
