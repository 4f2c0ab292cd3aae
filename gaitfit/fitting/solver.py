"""The solvers: a small Levenberg-Marquardt on the folded normal equations, optimistix's
Levenberg-Marquardt as the cross-check, and the two-stage (least squares, then
pseudo-Huber) run of one start.

:func:`lm` (Nielsen's damping update, Cholesky solves of
``(J^T J + lambda diag(J^T J)) step = -J^T r``) keeps its state in a typed
:class:`LMState` and reports an ``optimistix.RESULTS`` item, as :func:`solve_optimistix`
does.  Kept over a custom optimistix solver by measurement (``benchmarks/README.md``,
"Solver question"): the structured normal equations make a step ~8x cheaper than
optimistix's dense-QR LM and Nielsen's update takes fewer steps.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.flatten_util import ravel_pytree

from .forward import phase_pairs, shift_phase
from .normal import (
    _identity,
    expand_matrix,
    expand_residuals,
    group_order,
    normal_equations,
    reduced_normal_equations,
)
from .objective import prior_vectors, residuals, unrobust
from .problem import FitData, FitOptions, Prior, joint_selection, plain_residuals

__all__ = [
    "LAMBDA0",
    "STAT_TOL",
    "GAUGE",
    "RESULTS",
    "LMState",
    "Solution",
    "lm_init",
    "lm_step",
    "regauge",
    "lm",
    "solve_optimistix",
    "solve",
    "solve_robust",
    "result_of",
    "Run",
]

RESULTS = optx.RESULTS

#: initial damping (relative to diag(J^T J)), read when :func:`lm` is traced.  1e-3 held
#: the near-degenerate directions (variance inflation ~1e4, e.g. hip pitch vs tilt) back
#: by ~10x per step, so the last few steps converged linearly; 1e-4 measured: batch
#: trials 6.7 -> 5.1 steps, synthetic 3D/2D fits 1-3 fewer, the nine real files the same
#: total (``scripts/solver_steps.py``), the same optima (indices agree to 1e-7).
LAMBDA0 = 1e-4

#: the statistical stop (read when :func:`lm` is traced): a step whose Mahalanobis
#: length ``sqrt(step^T H step / sigma^2)`` (``sigma^2 = cost / dof``) is below this moves
#: every parameter, and every smooth index, by less than this fraction of its standard
#: error, so the fit has converged for every purpose the result serves (Bates & Watts
#: 1981's relative-offset criterion, in its Gauss-Newton-increment form).  The cost
#: tolerances alone kept the flexible model (issue 13) stepping along curved, weakly
#: identified valleys (path vs sway, phase vs heading) for 10-20 steps of relative
#: cost decreases 1e-5 .. 1e-8 that moved the indices by < 0.01 stderr.
STAT_TOL = 1e-2

#: move every trial point along the phase gauge to the priors' least (:func:`regauge`;
#: read when :func:`lm` is traced).  On: the torso-only batch of ``benchmarks/fit.py``
#: takes 15 LM steps (median; max 45) instead of 18 (max 187) and ends ~7x nearer the
#: optimum, since without it the statistical stop fired while the LM crept along the
#: gauge (``benchmarks/README.md``); ``population.json`` was refitted with it
GAUGE = True


class LMState(NamedTuple):
    """Levenberg-Marquardt state at the accepted point ``x`` (flat parameters, in
    ``ravel_pytree`` order), the normal equations
    (:func:`~.normal.reduced_normal_equations`, in solver order: the ``n_live``
    parameters that move a fitted joint, then the others, which only their priors
    hold).

    ``r``: the fitted joints' data residuals; ``g``: gradient (solver order);
    ``H_data``: the live block of the data-only Gauss-Newton matrix; ``h_prior``: the
    priors' diagonal Gauss-Newton terms (solver order; :meth:`H` is the live block of the
    whole, the rest of ``h_prior`` the other parameters' terms); ``cost``: total
    cost; ``lam``, ``nu``: Nielsen's damping and its growth factor; ``step``: iterations
    done (the first evaluates ``x0``); ``done``: a stopping rule fired."""

    x: jax.Array
    r: jax.Array
    g: jax.Array
    H_data: jax.Array
    h_prior: jax.Array
    cost: jax.Array
    lam: jax.Array
    nu: jax.Array
    step: jax.Array
    done: jax.Array

    def H(self):
        """The live block of the Gauss-Newton matrix (data and priors)."""
        nl = self.H_data.shape[0]
        return self.H_data + jnp.diag(self.h_prior[:nl])


class Solution(NamedTuple):
    """A solver's answer: ``theta`` (PyTree), ``steps``, ``result`` (an
    ``optimistix.RESULTS`` item), the data residuals at ``theta`` (robust ones when
    ``delta > 0``, :func:`~.objective.unrobust`) and the data-only ``J^T J``."""

    theta: dict
    steps: jax.Array
    result: RESULTS
    residuals: jax.Array
    H_data: jax.Array

    @property
    def converged(self):
        return self.result == RESULTS.successful


def lm_init(x0, n_res: int, n_live: int) -> LMState:
    """The state before the first (zero) step at ``x0`` (``n_res`` fitted residuals,
    ``n_live`` live parameters)."""
    p = x0.shape[0]
    zeros_ll = jnp.zeros((n_live, n_live), x0.dtype)
    return LMState(
        x=x0,
        r=jnp.zeros(n_res, x0.dtype),
        g=jnp.zeros(p, x0.dtype),
        H_data=zeros_ll,
        h_prior=jnp.zeros(p, x0.dtype),
        cost=jnp.asarray(jnp.inf, x0.dtype),
        lam=jnp.asarray(LAMBDA0, x0.dtype),
        nu=jnp.asarray(2.0, x0.dtype),
        step=jnp.asarray(0),
        done=jnp.asarray(False),
    )


def regauge(x, pairs, cm):
    """``x`` moved along the phase gauge (:func:`~.forward.shift_phase`) to where the
    priors (``cm``: :func:`~.objective.prior_vectors`) are least: the data residuals
    do not change, the cost can only fall.  Two guarded Newton steps on the angle ``a``
    (the priors' cost on the turned pairs, its derivatives in closed form).

    Only the priors pin the gauge, and they are weak: a Gauss-Newton step, linear in
    the parameters, cannot follow the gauge's circles, so the LM crept along it at a
    linear rate of ~0.98 per step (torso-only batch trials: 18 steps median, up to
    187; ``benchmarks/README.md``)."""
    ic, js, sg, h, _ = pairs
    c, m = cm
    xc, xs, uc, us = x[ic], x[js], c[ic] ** 2, c[js] ** 2
    mc, ms = m[ic], m[js]

    def terms(a):  # P(a) - P(0)'s constant part, P'(a), P''(a)
        co, si = jnp.cos(h * a), jnp.sin(h * a)
        yc, ys = xc * co - sg * xs * si, sg * xc * si + xs * co
        dc, ds = -h * sg * ys, h * sg * yc  # d/da of yc, ys; second: -h^2 yc, -h^2 ys
        ec, es = yc - mc, ys - ms
        p = jnp.sum(uc * ec**2 + us * es**2)
        d1 = 2.0 * jnp.sum(uc * ec * dc + us * es * ds)
        d2 = 2.0 * jnp.sum(uc * (dc**2 - h * h * ec * yc) + us * (ds**2 - h * h * es * ys))
        return p, d1, d2

    a = jnp.zeros((), x.dtype)
    p, d1, d2 = terms(a)
    for _ in range(2):
        a_new = a - d1 / jnp.where(d2 > 0, d2, 1.0)
        p_new, d1_new, d2_new = terms(a_new)
        ok = (d2 > 0) & jnp.isfinite(p_new) & (p_new < p)
        a, p, d1, d2 = (
            jnp.where(ok, u, v) for u, v in ((a_new, a), (p_new, p), (d1_new, d1), (d2_new, d2))
        )
    return shift_phase(x, a, pairs)


def lm_step(s: LMState, ne, pos, rtol, atol, gauge=None) -> LMState:
    """One Levenberg-Marquardt iteration (Nielsen's damping update) on the state ``s``;
    ``ne(x)`` returns :func:`~.normal.reduced_normal_equations` at the flat point ``x``
    and ``pos`` (static) is :func:`~.normal.group_order`'s.  ``gauge`` (optional):
    applied to every trial point (:func:`regauge`).

    The damped system ``(H + lam diag(H)) step = -g`` is block diagonal (the live
    block, then the dead parameters' diagonal): a Cholesky solve of the live block and
    a division for the rest, the same step as a solve of the whole.

    Stops (``done``) on a relative step below ``rtol``, a relative cost decrease below
    ``atol``, a step below :data:`STAT_TOL` standard errors, or a damping above 1e16
    (no descent left at working precision)."""
    nl = s.H_data.shape[0]
    h_dead = s.h_prior[nl:]
    h_live = jnp.diag(s.H_data) + s.h_prior[:nl]  # diag(H)
    dg = jnp.concatenate([h_live, h_dead])
    d = jnp.maximum(dg, 1e-12 * jnp.max(dg) + 1e-300)
    eye = np.eye(nl, dtype=bool)
    H = jnp.where(eye, h_live[:, None], s.H_data)  # s.H(), the diagonal replaced
    # H is exactly symmetric (assembled from mirrored blocks): no symmetrising pass
    A = jnp.where(eye, (h_live + s.lam * d[:nl])[:, None], s.H_data)  # H + lam diag(d)
    L = jax.lax.linalg.cholesky(A, symmetrize_input=False)
    step_live = -jax.scipy.linalg.cho_solve((L, True), s.g[:nl])
    l_dead = jnp.sqrt(h_dead + s.lam * d[nl:])  # the 1 x 1 Cholesky factors
    step_g = jnp.concatenate([step_live, -(s.g[nl:] / l_dead) / l_dead])
    step_g = jnp.where(jnp.all(jnp.isfinite(step_g)), step_g, jnp.zeros_like(step_g))
    step = step_g if _identity(pos) else step_g[pos]  # ravel order
    x_new = s.x + step
    if gauge is not None:
        x_new = gauge(x_new)
    r_new, cost_new, g_new, Hd_new, hp_new = ne(x_new)
    sl, sd = step_g[:nl], step_g[nl:]
    sHs = sl @ (H @ sl) + sd @ (h_dead * sd)  # step^T H step
    pred = -(2.0 * step_g @ s.g + sHs)
    rho = (s.cost - cost_new) / jnp.maximum(pred, 1e-300)
    ok = jnp.isfinite(cost_new) & (cost_new < s.cost)
    lam_new = jnp.where(
        ok, s.lam * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), s.lam * s.nu
    )
    nu_new = jnp.where(ok, 2.0, 2.0 * s.nu)
    small_step = jnp.linalg.norm(step) <= rtol * (jnp.linalg.norm(s.x) + rtol)
    small_gain = ok & ((s.cost - cost_new) <= atol * jnp.maximum(s.cost, 1e-300))
    # the damped step is shorter than the Gauss-Newton one along directions weaker than
    # lam diag(H): trusted only while the damping is small against the weak directions
    n_res = jnp.sum(s.r != 0)
    sigma2 = s.cost / jnp.maximum(n_res - x_new.shape[0], 1)
    small_offset = ok & (s.lam <= 1e-3) & (sHs <= STAT_TOL**2 * sigma2)
    done = (s.step > 0) & (small_step | small_gain | small_offset | (lam_new > 1e16))
    lam_new = jnp.where(s.step == 0, s.lam, lam_new)

    def pick(a, b):
        return jnp.where(ok, a, b)

    return LMState(
        x=pick(x_new, s.x),
        r=pick(r_new, s.r),
        g=pick(g_new, s.g),
        H_data=pick(Hd_new, s.H_data),
        h_prior=pick(hp_new, s.h_prior),
        cost=pick(cost_new, s.cost),
        lam=lam_new,
        nu=nu_new,
        step=s.step + 1,
        done=done,
    )


def result_of(done) -> RESULTS:
    """``RESULTS.successful`` where a stopping rule fired, else max steps reached."""
    return RESULTS.where(done, RESULTS.successful, RESULTS.nonlinear_max_steps_reached)


@jax.jit
def lm(theta0, data: FitData, prior: Prior, delta, max_steps, rtol, atol) -> Solution:
    """Levenberg-Marquardt from ``theta0`` on the normal equations
    (:func:`~.normal.reduced_normal_equations`: the parameters that move no fitted
    joint are solved apart, by a division; their steps, and the results, are those of
    a solve of the whole :func:`~.normal.normal_equations`).

    Every trial point is evaluated with its normal equations (one traced evaluation in
    the loop body keeps the compile short; a rejected step wastes one Jacobian).  The
    first iteration evaluates ``theta0`` itself (a zero step).  Numbers go in as arrays
    (``delta``: pseudo-Huber scale, 0 = least squares).
    """
    x0, unravel = ravel_pytree(theta0)
    pos, n_live = group_order(theta0, data)  # static
    cm = prior_vectors(theta0, prior)  # loop invariant

    pairs = phase_pairs(theta0)  # static; None: no phase gauge

    def ne(x):
        return reduced_normal_equations(unravel(x), data, prior, delta, cm)

    def gauge(x):
        return regauge(x, pairs, cm)

    def cond(s):
        return (s.step < max_steps) & (~s.done)

    n_res = data.obs.shape[0] * len(joint_selection(data)[0]) * data.obs.shape[2]
    s0 = lm_init(x0, n_res, n_live)
    g = None if pairs is None or not GAUGE else gauge
    s = jax.lax.while_loop(cond, lambda s: lm_step(s, ne, pos, rtol, atol, g), s0)
    r = expand_residuals(s.r, data)
    H_data = expand_matrix(s.H_data, pos)
    return Solution(unravel(s.x), s.step - 1, result_of(s.done), r, H_data)


@eqx.filter_jit
def solve_optimistix(theta0, data, prior, delta, max_steps, rtol, atol) -> Solution:
    """The same problem through optimistix's Levenberg-Marquardt (dense QR) on
    :func:`~.objective.residuals`: the cross-check (``FitOptions(solver="optimistix")``)
    and the benchmark's comparison.  ``max_steps``, ``rtol``, ``atol`` are static."""
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol)  # its default: lineax QR
    sol = optx.least_squares(
        residuals,
        solver,
        theta0,
        args=(data, prior, delta),
        max_steps=max_steps,
        throw=False,
    )
    th = sol.value
    r, _, _, _, Hd = normal_equations(th, data, prior, jnp.asarray(0.0))
    return Solution(th, sol.stats["num_steps"], sol.result, r, Hd)


def solve(theta0, data, prior, delta, opts: FitOptions) -> Solution:
    """One solve with ``opts.solver`` (``"lm"`` or ``"optimistix"``)."""
    if opts.solver == "optimistix":  # optimistix needs a static step cap
        return solve_optimistix(
            theta0, data, prior, delta, int(opts.max_steps), float(opts.rtol), float(opts.atol)
        )
    if opts.solver != "lm":
        raise ValueError(f"unknown solver {opts.solver!r}; use 'lm' or 'optimistix'")
    # numbers go in as arrays: Python scalars would be static and recompile per value
    return lm(
        theta0,
        data,
        prior,
        delta,
        np.asarray(opts.max_steps),
        np.asarray(opts.rtol, dtype=float),
        np.asarray(opts.atol, dtype=float),
    )


class Run(NamedTuple):
    """A finished start (numpy): ``theta``, total ``steps``, ``converged``, the plain
    data residuals, the data-only ``J^T J`` and the pseudo-Huber scale ``delta`` it was
    formed with (0: plain least squares)."""

    theta: dict
    steps: int
    converged: bool
    residuals: np.ndarray
    H_data: np.ndarray
    delta: float = 0.0

    @property
    def cost(self) -> float:
        return float(self.residuals @ self.residuals)


def solve_robust(theta0, data: FitData, prior: Prior, opts: FitOptions, robust: bool) -> Run:
    """A least-squares fit, then (``robust``, and only where a residual lies beyond 6
    robust SDs) a pseudo-Huber refit at 3 x the robust residual SD (floor 0.01 torso).

    The residuals returned are plain ones (the robust transform undone)."""
    sol = solve(theta0, data, prior, jnp.asarray(0.0), opts)
    steps_total = int(sol.steps)
    r = sol.residuals
    delta = 0.0
    if robust:
        # judged on the plain residuals (the 3D limb weight undone)
        rr = plain_residuals(r, data)
        wmask = np.repeat(np.asarray(data.w).reshape(-1), data.obs.shape[-1]) > 0
        rv = rr[wmask]
        sig = 1.4826 * np.median(np.abs(rv - np.median(rv))) if rv.size else 0.0
        # the robust refit only runs when there are outliers (residuals beyond 6 SD);
        # its scale has a floor of 0.01 torso (~5 mm) so clean data keep the L2 optimum
        sig = max(sig, 0.01 / 3.0)
        if rv.size and np.max(np.abs(rv)) > 6.0 * sig:
            delta = 3.0 * sig
            sol = solve(sol.theta, data, prior, jnp.asarray(delta), opts)
            steps_total += int(sol.steps)
            r = sol.residuals
            if opts.solver == "lm":
                r = unrobust(np.asarray(r), delta)
    return Run(
        sol.theta, steps_total, bool(sol.converged), np.asarray(r), np.asarray(sol.H_data), delta
    )
