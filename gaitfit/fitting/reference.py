"""Reference and batch paths that only tests and benchmarks import.

- :func:`predict_and_jac`, :func:`normal_equations_dense`: the full (T*13*D, P)
  Jacobian and its Gram matrix, the reference for the folded
  :func:`~.normal.normal_equations`;
- :func:`lm_many`: many same-shape fits on vmapped lanes refilled from a queue.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.flatten_util import ravel_pytree

from . import solver
from .forward import TWO_PI, dz_dphi, frame_z, phase_pairs, phase_terms, world_of
from .normal import group_order, reduced_normal_equations
from .objective import prior_residuals, prior_vectors, weighted_residuals
from .problem import Z2, Z3, FitData, Prior, ZLayout, joint_selection
from .solver import lm_init, lm_step, regauge

__all__ = ["predict_and_jac", "normal_equations_dense", "lm_many"]

Z = ZLayout


def predict_and_jac(theta, data: FitData):
    """Predicted joints (T, 13, D) and their Jacobian (T, 13, D, P) w.r.t. the flat
    parameter vector (``ravel_pytree`` order: sorted keys, each leaf raveled).

    The per-frame Jacobian ``dg/dz`` is analytic (:mod:`gaitfit.model.kinematics`) and
    the map from parameters to ``z`` is written down block by block (it is linear in
    most parameters), so no tangent is pushed through the model.
    """
    dim = data.dim
    world = world_of(dim)
    t = data.t
    Zf = frame_z(theta, data, dim)
    y, Jz = jax.vmap(lambda z: world(z, data.R_align))(Zf)  # (T,13,D), (T,13,D,nz)
    d2r = jnp.pi / 180.0
    phi, basis, _, b4, _ = phase_terms(theta, t)
    sn, cs = jnp.sin(TWO_PI * phi), jnp.cos(TWO_PI * phi)
    J_phi = jnp.einsum("tjdk,tk->tjd", Jz, dz_dphi(theta, data, Zf.shape[1]))
    T_per = jnp.exp(theta["log_T"])
    B = data.B
    lead = Jz.shape[:3]
    blocks = {}
    blocks["head"] = Jz[..., Z.HEAD]
    blocks["limb"] = d2r * jnp.einsum("tjdm,tk->tjdmk", Jz[..., Z.LIMB], basis).reshape(
        lead + (-1,)
    )
    blocks["log_L"] = (Jz[..., Z.SCALE] * jnp.exp(theta["log_L"]))[..., None]
    blocks["log_T"] = (J_phi * (-t / T_per)[:, None, None])[..., None]
    blocks["log_h"] = (Jz[..., Z.H] * jnp.exp(theta["log_h"]))[..., None]
    blocks["log_s"] = (Jz[..., Z.S] * jnp.exp(theta["log_s"]))[..., None]
    blocks["log_seg"] = Jz[..., Z.SEG] * jnp.exp(theta["log_seg"])
    blocks["osc"] = jnp.einsum("tjda,tk->tjdak", Jz[..., Z.OSC], b4).reshape(lead + (-1,))
    blocks["phase"] = J_phi[..., None]
    blocks["rot_h"] = (
        d2r * Jz[..., Z.HIP] * jnp.stack([sn, cs, jnp.ones_like(sn)], -1)[:, None, None, :]
    )
    blocks["rot_s"] = (
        d2r * Jz[..., Z.SHOULDER] * jnp.stack([-sn, -cs, jnp.ones_like(sn)], -1)[:, None, None, :]
    )
    if "torso_q" in theta:  # the flexible torso (forward.FLEX_KEYS)
        Jt = d2r * jnp.concatenate([Jz[..., Z.SHOULDER], Jz[..., Z.HIP]], -1)  # (..., 6)
        q_basis = [cs, sn, cs, sn]  # roll cos, yaw sin, pitch cos, pitch sin
        q_axis = [0, 1, 2, 2]
        blocks["torso_q"] = jnp.stack(
            [
                Jt[..., 3 * i + q_axis[k]] * q_basis[k][:, None, None]
                for i in range(2)
                for k in range(4)
            ],
            -1,
        )
        b2 = jnp.stack([jnp.cos(2 * TWO_PI * phi), jnp.sin(2 * TWO_PI * phi)], -1)
        blocks["torso_h2"] = jnp.einsum("tjda,tk->tjdak", Jt, b2).reshape(lead + (-1,))
    if "torso_c" in theta:  # the hip line's constant roll and yaw
        blocks["torso_c"] = d2r * Jz[..., Z.HIP][..., :2]
    if "seg_asym" in theta:
        blocks["seg_asym"] = Jz[..., Z.ASYM]
    b3 = d2r * jnp.stack([jnp.ones_like(cs), cs, sn], -1)
    for key, zs in (("axial", Z.AXIAL), ("axial_arm", Z.AXIAL_ARM)):  # femur, humerus
        if key in theta:
            blocks[key] = jnp.einsum("tjda,tk->tjdak", Jz[..., zs], b3).reshape(lead + (-1,))
    if "axial_h2" in theta:  # femur second harmonic
        b2f = d2r * jnp.stack([jnp.cos(2 * TWO_PI * phi), jnp.sin(2 * TWO_PI * phi)], -1)
        blocks["axial_h2"] = jnp.einsum("tjda,tk->tjdak", Jz[..., Z.AXIAL], b2f).reshape(
            lead + (-1,)
        )
    if dim == 3:
        blocks["heading"] = Jz[..., Z3.HEADING][..., None] * B[:, None, None, :]
        blocks["tilt"] = Jz[..., Z3.TILT]
        path = Z3.PATH
    else:
        blocks["az"] = Jz[..., Z2.AZIMUTH, None]
        blocks["el"] = Jz[..., Z2.ELEVATION, None]
        path = Z2.PATH
    blocks["path"] = jnp.einsum("tk,tjdc->tjdkc", B, Jz[..., path]).reshape(lead + (-1,))
    J = jnp.concatenate([blocks[k] for k in sorted(theta)], -1)
    return y, J


def normal_equations_dense(theta, data: FitData, prior: Prior, delta):
    """:func:`~.normal.normal_equations` (same returns) from the full (T*13*D, P)
    Jacobian of :func:`predict_and_jac` and an autodiff Jacobian of the priors."""
    y, Jy = predict_and_jac(theta, data)
    r, row = weighted_residuals(y, data.obs, data.w, data.unit, delta)
    J = Jy.reshape(r.shape[0], -1) * row.reshape(-1, 1)
    H_data = J.T @ J
    g = J.T @ r
    flat, unravel = ravel_pytree(theta)
    pr = prior_residuals(theta, prior)
    Jp = jax.jacfwd(lambda x: prior_residuals(unravel(x), prior))(flat)
    H = H_data + Jp.T @ Jp
    g = g + Jp.T @ pr
    cost = jnp.sum(r**2) + jnp.sum(pr**2)
    return r, cost, g, H, H_data


@eqx.filter_jit
def lm_many(theta0, data: FitData, prior: Prior, delta, max_steps, rtol, atol, lanes: int = 8):
    """Many independent fits of one shape (leading axis ``N`` on every leaf of
    ``theta0``, ``data`` and ``prior``) by :func:`~.solver.lm` on ``lanes`` vmapped
    lanes that are refilled from the queue as soon as their fit ends.

    A ``vmap`` of a whole fit runs until its slowest member converges (see
    ``shared/anchors/fit_bench.out``), while a sequential ``lax.map`` pays XLA's
    per-operation cost once per fit.  Here every iteration advances all lanes by one LM
    step; a lane whose fit has converged (or hit ``max_steps``) writes its result and
    loads the next problem, so lanes idle only at the very end of the queue.  Returns
    ``(theta (N, ...), steps (N,), converged (N,), cost (N,))``.  On one CPU core a
    ``lax.map`` of :func:`~.solver.lm` is still ~10 % faster on the benchmark's
    torso-only trials (median 5 steps, max 7 since the start follows the data); lanes
    pay where step counts spread widely or on an accelerator.
    """
    x0s = jax.vmap(lambda th: ravel_pytree(th)[0])(theta0)
    _, unravel = ravel_pytree(jax.tree.map(lambda a: a[0], theta0))
    n, p = x0s.shape
    d0 = jax.tree.map(lambda a: a[0], data)
    pos, n_live = group_order(jax.tree.map(lambda a: a[0], theta0), d0)  # static
    n_r = d0.obs.shape[0] * len(joint_selection(d0)[0]) * d0.obs.shape[2]
    lanes = min(int(lanes), n)

    def take(tree, idx):
        return jax.tree.map(lambda a: a[idx], tree)

    def where(mask, a, b):
        return jax.tree.map(
            lambda u, v: jnp.where(mask.reshape(mask.shape + (1,) * (u.ndim - 1)), u, v), a, b
        )

    idx0 = jnp.arange(lanes)
    S = jax.vmap(lambda x: lm_init(x, n_r, n_live))(x0s[idx0])
    carry = (
        S,
        idx0,
        take(data, idx0),
        take(prior, idx0),
        jnp.ones(lanes, bool),
        jnp.asarray(lanes),
        jnp.zeros((n, p), x0s.dtype),
        jnp.zeros(n, jnp.int32),
        jnp.zeros(n, bool),
        jnp.full(n, jnp.inf, x0s.dtype),
    )

    pairs = phase_pairs(jax.tree.map(lambda a: a[0], theta0))  # static, as lm's

    def step_one(s, d, pr):
        th1 = unravel(s.x)
        cm = prior_vectors(th1, pr)

        def ne(x):
            return reduced_normal_equations(unravel(x), d, pr, delta, cm)

        gauge = None if pairs is None or not solver.GAUGE else (lambda x: regauge(x, pairs, cm))
        return lm_step(s, ne, pos, rtol, atol, gauge)

    def body(c):
        S, idx, d, pr, active, nxt, out_x, out_it, out_ok, out_cost = c
        S = jax.vmap(step_one)(S, d, pr)
        fin = active & (S.done | (S.step >= max_steps))
        w = jnp.where(fin, idx, n)  # out of range: dropped
        out_x = out_x.at[w].set(S.x, mode="drop")
        out_it = out_it.at[w].set((S.step - 1).astype(jnp.int32), mode="drop")
        out_ok = out_ok.at[w].set(S.done, mode="drop")
        out_cost = out_cost.at[w].set(S.cost, mode="drop")
        new = nxt + jnp.cumsum(fin) - 1
        load = fin & (new < n)
        gi = jnp.clip(new, 0, n - 1)
        S = where(load, jax.vmap(lambda x: lm_init(x, n_r, n_live))(x0s[gi]), S)
        d = where(load, take(data, gi), d)
        pr = where(load, take(prior, gi), pr)
        idx = jnp.where(load, new, idx)
        active = (active & ~fin) | load
        return S, idx, d, pr, active, nxt + jnp.sum(fin), out_x, out_it, out_ok, out_cost

    c = jax.lax.while_loop(lambda c: jnp.any(c[4]), body, carry)
    return jax.vmap(unravel)(c[6]), c[7], c[8], c[9]
