"""Fitter benchmark: our jitted Levenberg-Marquardt (``gaitfit.fitting.lm``) against scipy
``least_squares(method="lm")`` (finite-difference and ``jax.jacfwd`` Jacobians) and
optimistix's Levenberg-Marquardt on the same residual, plus batch throughput.

    python benchmarks/fit.py                 # full: 4 cycles at 60 fps, 1000-trial batch
    python benchmarks/fit.py --quick --json  # 2 cycles at 30 fps, 200-trial batch

1. Single fit: a 3D walker (pattern 1.10-4.00, torso 500 mm, 5 mm 3D RMS noise, random
   rigid pose), prepared as :func:`gaitfit.fitting.fit` does (``setup_3d``, ``make_prior``)
   but *without* the frame/knot padding of ``pad_data``, so that the finite-difference
   Jacobian is not charged for the dead padded knots (``--padded`` also times ``lm`` on
   the padded problem, as ``fit`` runs it).  Every solver starts at the same ``x0`` and
   minimises the same residual (``residuals``, flattened with ``ravel_pytree``); the
   final costs are compared.  Times are the best of ``--repeats`` warm runs; compile time
   is the first call minus the warm time.
2. Batch: many independent short trials (one gait cycle at 30 fps, torso only: shoulder
   and hip markers, ``n_harmonics=1``, the nine Table 4 patterns with perturbed widths,
   rotations, period and pose), fitted by ``jax.vmap`` of ``lm`` over chunks (a vmapped
   while loop runs until its slowest member converges, so chunks limit the straggler
   cost) dispatched asynchronously, by ``jax.lax.map(batch_size=chunk)`` and by a Python
   loop of single fits.  Throughput in fits/s; compile time separately.

Targets (issue): speedup_vs_scipy_fd >= 30, speedup_vs_scipy_jax >= 10 (issue 13; 5 before it),
batch_fits_per_s >= 1000 on 2 cores.  The JSON object (``--json``) is the last line on
stdout; the table goes to stderr.  Timings on a shared machine are noisy: compare the
ratios, which are measured in the same run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor


def _pin(core=None):
    """Pin this process to one core (before jax starts its threads).

    On a shared 2-core machine XLA's CPU threads stall each other when another process
    holds a core (single warm fits measured 10 ms pinned and 18 ms - 1.9 s unpinned in
    the same minute), so every solver here runs on one core; scipy's MINPACK LM is
    single-threaded anyway.  ``--no-pin`` turns this off."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    c = _ALL_CPUS[-1] if core is None else core
    os.sched_setaffinity(0, {c})
    return c


def _xla_flags():
    """XLA flags for pinned single-core runs (before jax is imported; the 2-core batch's
    spawned workers inherit the environment): Eigen's intra-op thread pool off.  Pinned
    to one core, its threads only time-slice that core: the torso-only ``lax.map`` ran
    ~12 % faster per LM evaluation without it (``benchmarks/README.md``, batch2).  Not
    set with ``--no-pin``, nor over an ``XLA_FLAGS`` that already names it."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_multi_thread_eigen" not in flags:
        os.environ["XLA_FLAGS"] = (flags + " --xla_cpu_multi_thread_eigen=false").strip()


# the cores this process may use, read before it pins itself (children inherit the pin)
_ALL_CPUS = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]
if __name__ == "__main__" and "--no-pin" not in sys.argv:
    _PINNED = _pin()
    _xla_flags()
else:
    _PINNED = None

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from jax.flatten_util import ravel_pytree  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

import gaitfit.fitting as F  # noqa: E402
from gaitfit import runtime  # noqa: E402
from gaitfit.fitting import reference as ref  # noqa: E402
from gaitfit.model.patterns import PATTERNS, pattern  # noqa: E402
from gaitfit.model.walker import synthesize  # noqa: E402

warnings.simplefilter("ignore")

TORSO = ("r_shoulder", "l_shoulder", "r_hip", "l_hip")
RTOL = ATOL = 1e-8
MAX_STEPS = 200


def _log(*a):
    print(*a, file=sys.stderr, flush=True)


def _rot(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _observe(params, times, noise_mm, rng):
    tr = synthesize(params, times=times, units="mm", fps=1.0 / (times[1] - times[0]))
    pos = tr.positions @ _rot(rng).T + rng.uniform(-2000, 2000, 3)
    pos = pos + rng.normal(scale=noise_mm / np.sqrt(3), size=pos.shape)
    return tr.with_positions(pos).canonical()


def _prepare(traj, *, joints=None, period_s=None, opts=None, pad=False):
    """The problem as :func:`gaitfit.fitting.fit` builds it (3D, one start)."""
    opts = opts or F.FitOptions()
    theta, data, _, _ = F.setup_3d(traj, joints, period_s, None, opts)
    if pad:
        data, theta, _, _ = F.pad_data(data, theta)
    else:
        data = dataclasses.replace(data, joints=F.observed_joints(data.w))  # as pad_data does
    n_data = int(np.sum(data.w)) * 3
    prior = F.make_prior(theta, opts.prior_weight, n_data)
    return F.to_jnp(theta), F.to_jnp(data), prior


def _best(fn, n):
    ts, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def _first_and_best(fn, n):
    """``(warm s, compile s, output)``: the first call (compile + run), then the best of
    ``n`` warm calls; compile = first - warm."""
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    t, out = _best(fn, n)
    return t, max(first - t, 0.0), out


def _lm_args():
    return (jnp.asarray(0.0), jnp.asarray(MAX_STEPS), jnp.asarray(RTOL), jnp.asarray(ATOL))


# ---------------------------------------------------------------------------------------
def single(cycles, fps, repeats, scipy_repeats, padded):
    rng = np.random.default_rng(0)
    p = pattern("1.10-4.00", torso_length=500.0)
    times = np.arange(int(round(cycles * float(p.period_s) * fps))) / fps
    traj = _observe(p, times, 5.0, rng)
    th0, jd, prior = _prepare(traj)
    d0 = jnp.asarray(0.0)
    x0, unravel = ravel_pytree(th0)
    args = (jd, prior, d0)
    n_par = int(x0.size)
    res_j = jax.jit(lambda x: F.residuals(unravel(x), args))
    jac_j = jax.jit(jax.jacfwd(lambda x: F.residuals(unravel(x), args)))
    n_res = int(res_j(x0).size)
    _log(f"single fit: {len(times)} frames, {n_par} parameters, {n_res} residuals")

    def cost(x):
        r = np.asarray(res_j(jnp.asarray(x)))
        return 0.5 * float(r @ r)

    out = {"n_frames": len(times), "n_params": n_par, "n_residuals": n_res}

    # ours
    def ours():
        return jax.block_until_ready(F.lm(th0, jd, prior, *_lm_args()))

    t_ours, c_ours, o = _first_and_best(ours, repeats)
    out.update(warm_fit_s=t_ours, compile_s=c_ours, lm_steps=int(o.steps))
    costs = {"ours": cost(ravel_pytree(o.theta)[0])}
    conv = {"ours": bool(o.converged)}

    if padded:
        thp, jdp, prp = _prepare(traj, pad=True)

        def ours_p():
            return jax.block_until_ready(F.lm(thp, jdp, prp, *_lm_args()))

        tp, cp, _ = _first_and_best(ours_p, repeats)
        out.update(
            warm_fit_padded_s=tp,
            compile_padded_s=cp,
            padded_shape={
                "frames": int(jdp.obs.shape[0]),
                "params": int(ravel_pytree(thp)[0].size),
            },
        )

    # optimistix LM on the same residual
    def optx_run():
        return jax.block_until_ready(F.solve_optimistix(th0, jd, prior, d0, MAX_STEPS, RTOL, ATOL))

    t_optx, c_optx, oo = _first_and_best(optx_run, 1)  # slow: one warm run
    out.update(optimistix_s=t_optx, optimistix_compile_s=c_optx)
    out["optimistix_steps"] = int(oo.steps)
    costs["optimistix"] = cost(ravel_pytree(oo.theta)[0])
    conv["optimistix"] = bool(oo.converged)

    # scipy lm, same x0, same residual (jitted JAX -> numpy)
    x0n = np.asarray(x0)

    def f_np(x):
        return np.asarray(res_j(x))

    def j_np(x):
        return np.asarray(jac_j(x))

    f_np(x0n), j_np(x0n)  # compile
    kw = dict(method="lm", x_scale="jac", xtol=RTOL, ftol=ATOL, gtol=1e-12, max_nfev=100000)
    t_fd, rf = _best(lambda: least_squares(f_np, x0n, **kw), scipy_repeats)
    t_jx, rj = _best(lambda: least_squares(f_np, x0n, jac=j_np, **kw), scipy_repeats)
    costs["scipy_fd"], costs["scipy_jax"] = cost(rf.x), cost(rj.x)
    conv["scipy_fd"], conv["scipy_jax"] = bool(rf.status > 0), bool(rj.status > 0)
    out.update(
        scipy_fd_s=t_fd,
        scipy_jax_s=t_jx,
        scipy_fd_nfev=int(rf.nfev),
        scipy_jax_nfev=int(rj.nfev),
        scipy_jax_njev=int(rj.njev or 0),
    )
    # cost of one residual / one jacfwd Jacobian call through numpy (what scipy pays)
    out["residual_call_s"] = _best(lambda: f_np(x0n), 20)[0]
    out["jacfwd_call_s"] = _best(lambda: j_np(x0n), 10)[0]

    ref = min(costs.values())
    out["cost"] = costs
    out["cost_rel_diff"] = {k: (v - ref) / ref for k, v in costs.items()}
    out["converged"] = conv
    out["speedup_vs_scipy_fd"] = t_fd / t_ours
    out["speedup_vs_scipy_jax"] = t_jx / t_ours
    out["speedup_vs_optimistix"] = t_optx / t_ours
    return out


# ---------------------------------------------------------------------------------------
def _trials(n, seed=1):
    """``n`` one-cycle torso-only trials of identical shape (36 frames at 30 fps)."""
    rng = np.random.default_rng(seed)
    fps = 30.0
    times = np.arange(36) / fps
    opts = F.FitOptions(n_harmonics=1)
    ths, jds, prs, truth = [], [], [], []
    for i in range(n):
        base = pattern(PATTERNS[i % len(PATTERNS)], torso_length=500.0)
        f = rng.normal(size=4)
        p = base.__class__(
            shoulder_width=float(base.shoulder_width) * (1 + 0.05 * f[0]),
            hip_width=float(base.hip_width) * (1 + 0.05 * f[1]),
            shoulder_rotation_deg=np.asarray(base.shoulder_rotation_deg) * (1 + 0.1 * f[2]),
            hip_rotation_deg=np.asarray(base.hip_rotation_deg) * (1 + 0.1 * f[3]),
            period_s=float(base.period_s) * (1 + 0.03 * rng.normal()),
            phase=float(rng.uniform()),
            torso_length=500.0,
        )
        traj = _observe(p, times, 5.0, rng)
        # torso markers only: the period cannot be estimated without ankles, so the
        # nominal one (1.17 s) starts the fit (it is still a fitted parameter)
        th, jd, pr = _prepare(traj, joints=TORSO, period_s=float(base.period_s), opts=opts)
        ths.append(th)
        jds.append(jd)
        prs.append(pr)
        truth.append(float(p.shoulder_width) / (float(p.shoulder_width) + float(p.hip_width)))

    def stack(xs):
        return jax.tree.map(lambda *a: jnp.stack(a), *xs)

    return stack(ths), stack(jds), stack(prs), np.asarray(truth)


def _take(tree, i0, i1):
    return jax.tree.map(lambda a: a[i0:i1], tree)


def _lm1(th, jd, pr):
    """One fit: ``(theta, steps, converged)``."""
    sol = F.lm(th, jd, pr, *_lm_args())
    return sol.theta, sol.steps, sol.converged


def _core_worker(core, n, seed, reps, barrier, queue):
    """One of the 2-core batch workers: pinned to ``core``, fits ``n`` trials with a
    compiled ``lax.map`` (compiled and run once before the ``reps`` timed runs, each of
    which starts on the barrier so that both workers' timed runs overlap)."""
    _pin(core)
    jax.config.update("jax_enable_x64", True)
    TH, JD, PR, truth = _trials(n, seed=seed)
    fn = jax.jit(lambda th, jd, pr: jax.lax.map(lambda a: _lm1(*a)[:3], (th, jd, pr)))
    t0 = time.perf_counter()
    jax.block_until_ready(fn(TH, JD, PR))
    first = time.perf_counter() - t0
    ts = []
    for _ in range(reps):
        barrier.wait()
        t0 = time.perf_counter()
        res = jax.block_until_ready(fn(TH, JD, PR))
        ts.append(time.perf_counter() - t0)
    steps = np.asarray(res[1])
    queue.put(
        {
            "core": core,
            "n": n,
            "warm_s": ts,
            "first_s": first,
            "converged": int(np.asarray(res[2]).sum()),
            "steps_mean": float(steps.mean()),
            "steps_max": int(steps.max()),
        }
    )


def batch_two_cores(n, reps=3):
    """``n`` trials split over two processes, each pinned to its own core; ``reps``
    overlapping timed runs, the wall of each the slower worker's; fits/s from the
    median wall (the best one is reported too)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    half = [n // 2, n - n // 2]
    cores = (_ALL_CPUS + _ALL_CPUS)[:2]  # the parent's cores before it pinned itself
    procs = [
        ctx.Process(target=_core_worker, args=(cores[i], half[i], 11 + i, reps, barrier, queue))
        for i in (0, 1)
    ]
    own = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    for i, p in enumerate(procs):
        # start each worker already pinned: os.sched_setaffinity(0, ...) in the worker
        # pins only its calling thread, and the threads that importing jax starts (before
        # the worker runs) would keep the parent's core, so both workers' XLA work shared
        # one core (0.44 s per 100 trials in each worker against 0.17-0.20 s started
        # pinned, benchmarks/README.md)
        if own is not None:
            os.sched_setaffinity(0, {cores[i]})
        p.start()
    if own is not None:
        os.sched_setaffinity(0, own)
    outs = [queue.get(timeout=1800) for _ in procs]
    for p in procs:
        p.join()
    walls = [max(o["warm_s"][k] for o in outs) for k in range(reps)]
    wall = float(np.median(walls))
    v = {
        "fits_per_s": n / wall,
        "fits_per_s_best": n / min(walls),
        "wall_s": wall,
        "walls_s": walls,
        "compile_s": max(o["first_s"] - min(o["warm_s"]) for o in outs),
        "converged": sum(o["converged"] for o in outs),
        "workers": outs,
    }
    _log(
        f"  {'2 cores: 2 pinned processes':28s} {v['fits_per_s']:8.1f} fits/s  wall "
        f"{wall:7.2f} s  compile {v['compile_s']:6.1f} s  converged {v['converged']}/{n}  "
        f"(median of {reps} runs; best {v['fits_per_s_best']:.1f} fits/s)"
    )
    return v


def batch(n, chunks, laxmap_chunks, threads, seq_n, reps, lanes=(8,), two_cores=True):
    t0 = time.perf_counter()
    TH, JD, PR, truth = _trials(n)
    _log(f"batch: built {n} trials in {time.perf_counter() - t0:.1f} s")
    P = int(ravel_pytree(_take(TH, 0, 1))[0].size)
    out = {
        "n_trials": n,
        "trial": {"frames": int(JD.obs.shape[1]), "params": P, "joints": list(TORSO)},
        "variants": {},
    }
    vm = jax.jit(jax.vmap(_lm1))

    def summarise(name, t, compile_s, res, extra=None):
        th, steps, conv = res[0], np.asarray(res[1]), np.asarray(res[2])
        s, h = np.exp(np.asarray(th["log_s"])), np.exp(np.asarray(th["log_h"]))
        cm_err = np.abs(s / (s + h) - truth[: len(s)])
        v = {
            "fits_per_s": len(steps) / t,
            "wall_s": t,
            "compile_s": compile_s,
            "converged": int(conv.sum()),
            "steps_median": float(np.median(steps)),
            "steps_max": int(steps.max()),
            "cm_abs_err_median": float(np.median(cm_err)),
            **(extra or {}),
        }
        out["variants"][name] = v
        _log(
            f"  {name:28s} {v['fits_per_s']:8.1f} fits/s  wall {t:7.2f} s  compile "
            f"{compile_s:6.1f} s  converged {v['converged']}/{len(steps)}  steps med "
            f"{v['steps_median']:.0f} max {v['steps_max']}"
        )

    def cat(parts):
        return jax.tree.map(lambda *a: jnp.concatenate(a), *parts)

    # chunked vmap, chunks dispatched asynchronously (XLA's CPU client may overlap them)
    for c in chunks:
        n_c = (n // c) * c
        if n_c == 0:
            continue

        def run(c=c, n_c=n_c):
            outs = [
                vm(_take(TH, i, i + c), _take(JD, i, i + c), _take(PR, i, i + c))
                for i in range(0, n_c, c)
            ]
            return jax.block_until_ready(cat([(o[0], o[1], o[2]) for o in outs]))

        t0 = time.perf_counter()
        jax.block_until_ready(vm(_take(TH, 0, c), _take(JD, 0, c), _take(PR, 0, c)))
        first = time.perf_counter() - t0
        t, res = _best(run, reps)
        steps = np.asarray(res[1]).reshape(-1, c)
        eff = float(steps.sum() / (steps.max(1).sum() * c))
        summarise(
            f"vmap chunk={c}",
            t * n / n_c,
            max(first - t * c / n_c, 0.0),
            res,
            {"chunk": c, "lane_efficiency": eff, "n_timed": n_c},
        )
        if threads > 1:
            # the same chunks from `threads` Python threads (each blocks on its own chunk)
            def run_t(c=c, n_c=n_c):
                def one(i):
                    o = vm(_take(TH, i, i + c), _take(JD, i, i + c), _take(PR, i, i + c))
                    return jax.block_until_ready((o[0], o[1], o[2]))

                with ThreadPoolExecutor(threads) as ex:
                    return cat(list(ex.map(one, range(0, n_c, c))))

            t, res = _best(run_t, reps)
            summarise(
                f"vmap chunk={c} x{threads} threads",
                t * n / n_c,
                0.0,
                res,
                {"chunk": c, "threads": threads, "n_timed": n_c},
            )

    # jax.lax.map(batch_size=chunk) over the whole batch in one call
    for c in laxmap_chunks:
        bs = None if c <= 1 else c  # batch_size=None: a compiled sequential loop
        lm_map = jax.jit(
            lambda th, jd, pr, bs=bs: jax.lax.map(
                lambda a: _lm1(*a)[:3], (th, jd, pr), batch_size=bs
            )
        )
        t0 = time.perf_counter()
        jax.block_until_ready(lm_map(TH, JD, PR))
        first = time.perf_counter() - t0
        t, res = _best(lambda lm_map=lm_map: jax.block_until_ready(lm_map(TH, JD, PR)), 3)
        summarise(f"lax.map batch_size={bs}", t, max(first - t, 0.0), res, {"chunk": c})

    # vmapped lanes refilled from the queue as fits end (gaitfit.fitting.reference.lm_many)
    for L in lanes:

        def run_l(L=L):
            return jax.block_until_ready(ref.lm_many(TH, JD, PR, *_lm_args(), lanes=L))

        t, c, res = _first_and_best(run_l, reps)
        summarise(f"lane refill, {L} lanes", t, c, res, {"lanes": L})

    # sequential Python loop of single jitted fits (no vmap)
    if seq_n:
        k = min(seq_n, n)
        one = _take(TH, 0, 1), _take(JD, 0, 1), _take(PR, 0, 1)
        sq = [jax.tree.map(lambda a, i=i: a[i], (TH, JD, PR)) for i in range(k)]
        t0 = time.perf_counter()
        jax.block_until_ready(_lm1(*sq[0]))
        first = time.perf_counter() - t0
        del one

        def run_seq():
            return [jax.block_until_ready(_lm1(*a)) for a in sq]

        t, res = _best(run_seq, 1)
        stacked = (
            jax.tree.map(lambda *a: jnp.stack(a), *[r[0] for r in res]),
            jnp.stack([r[1] for r in res]),
            jnp.stack([r[2] for r in res]),
        )
        summarise("sequential single fits", t, max(first - t / k, 0.0), stacked, {"n_timed": k})

    best = max(out["variants"].items(), key=lambda kv: kv[1]["fits_per_s"])
    out["best_variant_one_core"] = best[0]
    out["one_core_fits_per_s"] = best[1]["fits_per_s"]
    two = batch_two_cores(n) if two_cores else None
    if two is not None:
        out["variants"]["2 cores: lax.map in 2 pinned processes"] = two
        best = ("2 cores: lax.map in 2 pinned processes", two)
    out["best_variant"] = best[0]
    out["batch_fits_per_s"] = best[1]["fits_per_s"]
    out["chunk"] = best[1].get("chunk")
    out["batch_compile_s"] = best[1]["compile_s"]
    return out


# ---------------------------------------------------------------------------------------
def _optx_manual(fn_y, y0, to_x, cost, step_size0, max_steps):
    """optimistix's LM stepped from Python on ``fn_y(y)`` from ``y0`` (initial trust
    region ``step_size0``, i.e. damping ``1 / step_size0`` on the identity): the steps
    to optimistix's own stop and to :func:`gaitfit.fitting.lm`'s stopping rule (relative
    step below ``RTOL`` or relative cost decrease below ``ATOL``, in x-space), with the
    cost at each."""
    import equinox as eqx
    import optimistix as optx

    solver = optx.LevenbergMarquardt(rtol=RTOL, atol=ATOL)

    def fn(y, args):
        return fn_y(y), None

    f_struct = jax.eval_shape(fn_y, y0)
    state = solver.init(fn, y0, None, {}, f_struct, None, frozenset())
    state = eqx.tree_at(lambda s: s.search_state.step_size, state, jnp.asarray(step_size0))
    step = eqx.filter_jit(lambda y, st: solver.step(fn, y, None, {}, st, frozenset())[:2])
    y, c_prev = y0, float("inf")
    out = {"optx_stop": None, "our_stop": None}
    for k in range(1, max_steps + 1):
        y_eval = state.y_eval
        y_new, state = step(y, state)
        x_prev, x_new = np.asarray(to_x(y)), np.asarray(to_x(y_new))
        accepted = k == 1 or not np.array_equal(np.asarray(y_new), np.asarray(y))
        c_new = float(cost(to_x(y_new)))
        dx = np.asarray(to_x(y_eval)) - x_prev
        if k > 1 and out["our_stop"] is None:
            small_step = np.linalg.norm(dx) <= RTOL * (np.linalg.norm(x_prev) + RTOL)
            small_gain = accepted and (c_prev - c_new) <= ATOL * max(c_prev, 1e-300)
            if small_step or small_gain:
                out["our_stop"], out["cost_at_our_stop"] = k - 1, c_new
        y, c_prev = y_new, (c_new if accepted else c_prev)
        del x_new
        if bool(state.terminate):
            out["optx_stop"], out["cost_at_optx_stop"] = k - 1, c_new
            break
    out["final_cost"] = c_prev
    return out


def solver_question(cycles, fps, repeats):
    """Where optimistix LM's extra steps come from (``--solver-question``): the single-fit
    problem, optimistix's LM as is, in variables scaled by ``sqrt(diag(J^T J))`` at the
    start, and scaled with our initial damping (1e-4 relative), each counted to its own
    stop and to our stopping rule; steps exclude the first evaluation of ``x0`` (as
    :func:`gaitfit.fitting.lm` counts them)."""
    import optimistix as optx

    rng = np.random.default_rng(0)
    p = pattern("1.10-4.00", torso_length=500.0)
    times = np.arange(int(round(cycles * float(p.period_s) * fps))) / fps
    th0, jd, prior = _prepare(_observe(p, times, 5.0, rng))
    d0 = jnp.asarray(0.0)
    x0, unravel = ravel_pytree(th0)
    args = (jd, prior, d0)

    def res_x(x):
        return F.residuals(unravel(x), args)

    cost = jax.jit(lambda x: jnp.sum(res_x(x) ** 2))
    t_ours, c_ours, o = _first_and_best(
        lambda: jax.block_until_ready(F.lm(th0, jd, prior, *_lm_args())), repeats
    )
    out = {
        "n_params": int(x0.size),
        "ours": {"steps": int(o.steps), "warm_s": t_ours, "compile_s": c_ours,
                 "cost": float(cost(ravel_pytree(o.theta)[0]))},
    }  # fmt: skip
    H0 = np.asarray(jax.jit(F.normal_equations)(th0, jd, prior, d0)[3])
    D = np.sqrt(np.diag(H0))
    D = jnp.asarray(np.where(D > 0, D, 1.0))

    def to_x_scaled(y):
        return x0 + y / D

    variants = {
        "optimistix as is": (res_x, x0, lambda y: y, 1.0),
        "optimistix scaled": (lambda y: res_x(to_x_scaled(y)), jnp.zeros_like(x0), to_x_scaled, 1.0),
        "optimistix scaled, lambda0 1e-4": (
            lambda y: res_x(to_x_scaled(y)), jnp.zeros_like(x0), to_x_scaled, 1e4,
        ),
    }  # fmt: skip
    for name, (fn_y, y0, to_x, s0) in variants.items():
        v = _optx_manual(fn_y, y0, to_x, cost, s0, MAX_STEPS)
        if s0 == 1.0:  # the same through optx.least_squares, timed (step_size0 is 1 there)
            solver = optx.LevenbergMarquardt(rtol=RTOL, atol=ATOL)

            @jax.jit
            def solve(y0, fn_y=fn_y, solver=solver):
                sol = optx.least_squares(
                    lambda y, a: fn_y(y), solver, y0, max_steps=MAX_STEPS, throw=False
                )
                return sol.value, sol.stats["num_steps"]

            t, c, (_, n_steps) = _first_and_best(
                lambda y0=y0, solve=solve: jax.block_until_ready(solve(y0)), 1
            )
            v.update(warm_s=t, compile_s=c, num_steps=int(n_steps),
                     per_step_vs_ours=(t / int(n_steps)) / (t_ours / (int(o.steps) + 1)))  # fmt: skip
        out[name] = v
        _log(f"  {name:34s} {v}")
    _log(f"  ours: {out['ours']}")
    return out


# ---------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 cycles at 30 fps, 200 trials")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--batch", type=int, default=None, help="number of batch trials")
    ap.add_argument("--chunks", default=None, help="comma-separated vmap chunk sizes")
    ap.add_argument(
        "--laxmap", default=None, help="comma-separated lax.map batch sizes (1: sequential)"
    )
    ap.add_argument(
        "--threads", type=int, default=1, help="also dispatch the chunks from N Python threads"
    )
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--padded", action="store_true", help="also time the padded problem")
    ap.add_argument("--lanes", default=None, help="comma-separated lane counts of lm_many")
    ap.add_argument("--no-pin", action="store_true", help="do not pin to one core")
    ap.add_argument("--one-core", action="store_true", help="skip the 2-process batch run")
    ap.add_argument(
        "--solver-question",
        action="store_true",
        help="only: optimistix LM's steps with our scaling, damping start and stopping rule",
    )
    a = ap.parse_args(argv)
    runtime.enable_float64()  # as the gaitfit programs (import gaitfit no longer does it)
    q = a.quick
    cycles, fps = (2.0, 30.0) if q else (4.0, 60.0)
    n = a.batch or (200 if q else 1000)
    chunks = [int(c) for c in (a.chunks or ("" if q else "8,16,64")).split(",") if c]
    lanes = [int(c) for c in (a.lanes or ("8" if q else "4,8,16")).split(",") if c]
    lax_chunks = [int(c) for c in (a.laxmap or ("1" if q else "1,16")).split(",") if c]
    repeats = a.repeats or (5 if q else 7)
    from importlib.metadata import version

    info = {
        "python": sys.version.split()[0],
        "jax": jax.__version__,
        "jaxlib": version("jaxlib"),
        "optimistix": version("optimistix"),
        "scipy": version("scipy"),
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
        "sched_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load_avg_start": list(os.getloadavg()),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.platform(),
        "devices": [str(d) for d in jax.devices()],
        "mode": "quick" if q else "full",
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "pinned_core": _PINNED,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }
    _log("versions:", {k: info[k] for k in ("jax", "jaxlib", "optimistix", "scipy", "cpu_count")})
    t_all = time.perf_counter()
    if a.solver_question:
        res = solver_question(cycles, fps, repeats)
        if a.json:
            print(json.dumps(res))
        return res
    s = single(cycles, fps, repeats, 2 if q else 3, a.padded)
    _log(
        f"\n{'solver':34s} {'warm s':>9s} {'compile s':>9s} {'ours x':>7s} {'cost':>12s} "
        f"{'rel diff':>9s} {'conv':>5s}"
    )
    rows = [
        ("ours (lm)", s["warm_fit_s"], s["compile_s"], "ours"),
        (
            "optimistix LM (solve_optimistix)",
            s["optimistix_s"],
            s["optimistix_compile_s"],
            "optimistix",
        ),
        ("scipy lm, FD jacobian", s["scipy_fd_s"], None, "scipy_fd"),
        ("scipy lm, jitted jacfwd", s["scipy_jax_s"], None, "scipy_jax"),
    ]
    for name, t, c, k in rows:
        cs = "-" if c is None else f"{c:.1f}"
        _log(
            f"{name:34s} {t:9.4f} {cs:>9s} {t / s['warm_fit_s']:7.2f} {s['cost'][k]:12.4f} "
            f"{s['cost_rel_diff'][k]:9.1e} {str(s['converged'][k]):>5s}"
        )
    _log(
        f"(ours {s['lm_steps']} steps; optimistix {s['optimistix_steps']}; scipy FD nfev "
        f"{s['scipy_fd_nfev']}, scipy jac nfev {s['scipy_jax_nfev']} njev "
        f"{s['scipy_jax_njev']}; one residual call {s['residual_call_s'] * 1e3:.2f} ms, one "
        f"jacfwd call {s['jacfwd_call_s'] * 1e3:.2f} ms)"
    )
    if "warm_fit_padded_s" in s:
        _log(f"padded problem as fit() runs it {s['padded_shape']}: {s['warm_fit_padded_s']:.4f} s")
    _log(f"\nbatch of {n} one-cycle torso-only fits:")
    b = batch(
        n, chunks, lax_chunks, a.threads, 20 if q else 50, 1 if q else 2, lanes, not a.one_core
    )
    targets = {
        "speedup_vs_scipy_fd": {"target": 30.0, "value": s["speedup_vs_scipy_fd"]},
        "speedup_vs_scipy_jax": {"target": 10.0, "value": s["speedup_vs_scipy_jax"]},
        "batch_fits_per_s": {"target": 1000.0, "value": b["batch_fits_per_s"]},
    }
    for v in targets.values():
        v["met"] = bool(v["value"] >= v["target"])
    info["load_avg_end"] = list(os.getloadavg())
    info["total_s"] = time.perf_counter() - t_all
    res = {
        "speedup_vs_scipy_fd": s["speedup_vs_scipy_fd"],
        "speedup_vs_scipy_jax": s["speedup_vs_scipy_jax"],
        "speedup_vs_optimistix": s["speedup_vs_optimistix"],
        "batch_fits_per_s": b["batch_fits_per_s"],
        "compile_s": s["compile_s"],
        "warm_fit_s": s["warm_fit_s"],
        "scipy_fd_s": s["scipy_fd_s"],
        "scipy_jax_s": s["scipy_jax_s"],
        "optimistix_s": s["optimistix_s"],
        "n_params": s["n_params"],
        "n_residuals": s["n_residuals"],
        "targets": targets,
        "single": s,
        "batch": b,
        "machine": info,
        "jax_version": jax.__version__,
        "cpu_count": os.cpu_count(),
    }
    _log(
        "\ntargets:",
        {k: (round(v["value"], 2), "met" if v["met"] else "MISSED") for k, v in targets.items()},
    )
    if a.json:
        print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
