"""The Gauss-Newton normal equations, folded through the per-frame vector ``z``.

``J_t = Jz_t A_t``: frame ``t``'s residual rows depend on the parameters only through
``z`` (:mod:`.forward`), so ``J^T J = sum_t A_t^T (Jz_t^T Jz_t) A_t``.  The rows of a
frame are first folded into a small ``z``-space matrix, and every parameter moves one
component of ``z`` through a time basis it shares with its group (:func:`param_groups`),
so the sum over frames is one GEMM per pair of groups.  ~15x fewer operations than the
dense Jacobian (:func:`gaitfit.fitting.reference.normal_equations_dense`, the tests'
reference).  Only the observed joints and the ``z`` components that move them enter.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..model.kinematics import ALL_JOINTS
from .forward import dz_dphi, fourier_basis, frame_z, world_of
from .objective import prior_terms, weighted_residuals
from .problem import Z3, FitData, Prior, ZLayout, joint_selection, z_layout

__all__ = [
    "param_groups",
    "grouped_normal_matrix",
    "frame_scores",
    "group_order",
    "reduced_normal_equations",
    "expand_residuals",
    "expand_matrix",
    "normal_equations",
]

_D2R = np.pi / 180.0
Z = ZLayout


def _range(s: slice) -> np.ndarray:
    return np.arange(s.start, s.stop)


def param_groups(theta, data: FitData, zlive=None):
    """How the flat parameters enter the per-frame vector ``z``, grouped by time basis.

    Every parameter moves exactly one component of ``z`` (or of the gait phase ``phi``,
    kept as a virtual component ``nz``) with a per-frame coefficient that factorises as
    ``u[t, i] * basis[t, k]``: the limb coefficients share the Fourier basis, the path and
    heading coefficients the B-spline basis (one group), and the remaining parameters
    (scalars, the oscillation's 4 terms, and phase and ``log_T``, which act on ``phi``)
    each have a constant coefficient ``c`` times one of a few shared time courses (1,
    cos f, sin f, cos 2f, sin 2f, ``-t/T``): one factored group.  Returns ``(groups, pos)``: a list
    of ``(z_index (n,), u (T, n) or None, basis (T, K), sel)``, whose parameters are
    the products ``(i, k)`` in that order (``sel`` None) or, for the factored group,
    ``sel = (rows, c)``: the parameters are the products ``rows`` (``i K + k``) scaled
    by ``c``; group after group; and ``pos`` (P,), the position in that order of each
    parameter in ``ravel_pytree`` order (sorted keys, each leaf raveled).

    ``zlive`` (static, default all): the z components that move a fitted joint
    (:func:`~.problem.joint_selection`); the returned ``z_index`` are positions in
    ``zlive`` (``len(zlive)`` for ``phi``), and parameters of the other components,
    whose data-only rows of ``J`` are zero, are left out of the groups and placed after
    them in ``pos``.
    """
    dim = data.dim
    lay = z_layout(dim)
    nz = lay.SIZE
    t = data.t
    _, FB = fourier_basis(theta, t)  # 1, cos f, sin f, cos 2f, sin 2f, ... (shared)
    B = data.B
    nb, kl = B.shape[1], int(np.shape(theta["limb"])[-1])
    basis = FB[:, :kl]
    sizes = {k: int(np.size(theta[k])) for k in theta}
    offset, o = {}, 0
    for k in sorted(theta):
        offset[k] = o
        o += sizes[k]
    zlive = np.arange(nz) if zlive is None else np.asarray(zlive)
    at = {int(zi): i for i, zi in enumerate(zlive)} | {nz: len(zlive)}
    groups, order, dead = [], [], []  # ravel indices of the parameters, in group order

    def add(z, u, bas, ravel_idx):
        z = np.asarray(z)
        idx = np.asarray(ravel_idx).reshape(len(z), -1)  # parameter (i, k): row i
        m = np.array([int(zi) in at for zi in z])
        dead.extend(int(i) for i in idx[~m].reshape(-1))
        if m.any():
            zl = np.array([at[int(zi)] for zi in z[m]])
            groups.append((zl, None if u is None else u[:, np.flatnonzero(m)], bas, None))
            order.extend(int(i) for i in idx[m].reshape(-1))

    # limb (8, 2, kl): z = LIMB + (2 m + a), parameter (i, k) is already ravel order
    add(_range(Z.LIMB), None, _D2R * basis, offset["limb"] + np.arange(16 * kl))
    # path (nb, dim): parameter (i = axis c, k = knot) is ravel index k * dim + c; the
    # 3D heading (nb,) shares the B-spline basis: one group (fewer pairs of groups)
    z_b = _range(lay.PATH)
    idx_b = offset["path"] + np.arange(nb)[None, :] * dim + np.arange(dim)[:, None]
    if dim == 3:
        z_b = np.r_[z_b, Z3.HEADING]
        idx_b = np.concatenate([idx_b, offset["heading"] + np.arange(nb)[None, :]])
    add(z_b, None, B, idx_b)
    # scalars: (key, element) -> z, coefficient c, time course F[:, f]: u(t) = c F[t, f].
    # One factored group (z, F) whose (i, k) products are not all parameters: the block
    # GEMMs run over the distinct z and the few shared time courses F (1, cos f, sin f
    # and, with the flexible torso, cos 2f, sin 2f), then the parameters' rows are
    # gathered and scaled by c.  (As a plain group with one u per parameter, the
    # scalars-scalars block was a (T, n^2) gather and matvec: the largest kernel.)
    sh, hp = Z.SHOULDER.start, Z.HIP.start
    ONE, COS, SIN, COS2, SIN2 = range(5)
    sc = [
        ("rot_s", 0, sh, -_D2R, SIN),
        ("rot_s", 1, sh + 1, -_D2R, COS),
        ("rot_s", 2, sh + 2, _D2R, ONE),
        ("rot_h", 0, hp, _D2R, SIN),
        ("rot_h", 1, hp + 1, _D2R, COS),
        ("rot_h", 2, hp + 2, _D2R, ONE),
        ("log_s", 0, Z.S, jnp.exp(theta["log_s"]), ONE),
        ("log_h", 0, Z.H, jnp.exp(theta["log_h"]), ONE),
    ]
    sc += [("log_seg", i, Z.SEG.start + i, jnp.exp(theta["log_seg"][i]), ONE) for i in range(4)]
    sc += [("head", 0, Z.HEAD.start, 1.0, ONE), ("head", 1, Z.HEAD.start + 1, 1.0, ONE)]
    sc += [("log_L", 0, Z.SCALE, jnp.exp(theta["log_L"]), ONE)]
    if "seg_asym" in theta:
        sc += [("seg_asym", i, Z.ASYM.start + i, 1.0, ONE) for i in range(4)]
    # the flexible model's Fourier terms (forward.FLEX_KEYS, deg -> rad) join the scalars'
    # group: as groups of their own (one per basis) they tripled the pairs of groups, and
    # a torso-only batch fit's time per LM step with them (benchmarks/README.md)
    if "torso_q" in theta:  # (2, 4): rows shoulder, hip; roll cos, yaw sin, pitch cos, sin
        for i, base in enumerate((sh, hp)):
            zs_q = (base, base + 1, base + 2, base + 2)
            for k, (zq, fq) in enumerate(zip(zs_q, (COS, SIN, COS, SIN), strict=True)):
                sc.append(("torso_q", 4 * i + k, zq, _D2R, fq))
        tz = np.r_[_range(Z.SHOULDER), _range(Z.HIP)]
        for a in range(6):  # torso_h2 (6, 2): cos 2f, sin 2f
            sc += [("torso_h2", 2 * a, int(tz[a]), _D2R, COS2)]
            sc += [("torso_h2", 2 * a + 1, int(tz[a]), _D2R, SIN2)]
    for key, zs in (("axial", Z.AXIAL), ("axial_arm", Z.AXIAL_ARM)):  # femur, humerus (2, 3)
        if key in theta:  # const, cos f, sin f (deg)
            for i in range(2):
                sc += [
                    (key, 3 * i + k, zs.start + i, _D2R, f) for k, f in enumerate((ONE, COS, SIN))
                ]
    if "torso_c" in theta:  # (2,): the hip line's constant roll, yaw
        sc += [("torso_c", 0, hp, _D2R, ONE), ("torso_c", 1, hp + 1, _D2R, ONE)]
    if "axial_h2" in theta:  # (2, 2): femur cos 2f, sin 2f (with torso_q: F has them)
        for i in range(2):
            sc += [
                ("axial_h2", 2 * i + k, Z.AXIAL.start + i, _D2R, f)
                for k, f in ((0, COS2), (1, SIN2))
            ]
    if dim == 3:
        sc += [("tilt", 0, Z3.TILT.start, 1.0, ONE), ("tilt", 1, Z3.TILT.start + 1, 1.0, ONE)]
    else:
        sc += [("az", 0, lay.AZIMUTH, 1.0, ONE), ("el", 0, lay.ELEVATION, 1.0, ONE)]
    # the oscillation (3, 4: cos f, sin f, cos 2f, sin 2f) and the phase and log_T (on
    # phi: 1 and -t/T) join the factored group too: as groups of their own they were 7
    # more block GEMMs and gathers per evaluation
    F = [FB[:, :5], (-t / jnp.exp(theta["log_T"]))[:, None]]  # 1 .. sin 2f, -t/T
    for a in range(3):
        for k, f in enumerate((COS, SIN, COS2, SIN2)):
            sc.append(("osc", 4 * a + k, Z.OSC.start + a, 1.0, f))
    sc += [("phase", 0, nz, 1.0, ONE), ("log_T", 0, nz, 1.0, SIN2 + 1)]
    F = jnp.concatenate(F, -1)
    live = [p for p in sc if int(p[2]) in at]
    dead.extend(offset[k] + i for k, i, zi, _, _ in sc if int(zi) not in at)
    if live:
        zd = list(dict.fromkeys(int(p[2]) for p in live))  # distinct z, first seen first
        sel = np.array([zd.index(int(zi)) * F.shape[1] + f for _, _, zi, _, f in live])
        coef = jnp.stack([jnp.asarray(c, F.dtype).reshape(()) for _, _, _, c, _ in live])
        groups.append((np.array([at[zi] for zi in zd]), None, F, (sel, coef)))
        order.extend(offset[k] + i for k, i, _, _, _ in live)
    order = np.asarray(order + dead)
    assert np.array_equal(np.sort(order), np.arange(o)), "parameter groups miss a leaf"
    pos = np.empty(o, dtype=int)
    pos[order] = np.arange(o)
    return groups, pos


def _n_params(group) -> int:
    z, _, basis, sel = group
    return len(z) * basis.shape[1] if sel is None else len(sel[0])


def _select(x, sel, axis):
    """A factored group's parameters out of its ``(i, k)`` products along ``axis``."""
    if sel is None:
        return x
    rows, coef = sel
    x = jnp.take(x, rows, axis=axis)
    return x * (coef if axis == x.ndim - 1 or x.ndim == 1 else coef[:, None])


def _diagonal_block(Mz, z, u, basis, sel):
    """A group's own block of :func:`grouped_normal_matrix`: the GEMM over the pairs
    ``i <= j`` of its z and ``k <= l`` of its time courses only (the block is
    symmetric in both: ~1/4 of the products), the block gathered from them."""
    n, K = len(z), basis.shape[1]
    iu, ju = np.triu_indices(n)
    ku, lu = np.triu_indices(K)
    M = Mz[:, z[iu], z[ju]]
    if u is not None:
        M = M * u[:, iu] * u[:, ju]
    C = (M.T @ (basis[:, ku] * basis[:, lu])).reshape(-1)  # (pairs i<=j) x (pairs k<=l)
    pz, pk = np.empty((n, n), int), np.empty((K, K), int)
    pz[iu, ju] = pz[ju, iu] = np.arange(iu.size)
    pk[ku, lu] = pk[lu, ku] = np.arange(ku.size)
    rows = np.arange(n * K) if sel is None else np.asarray(sel[0])
    i, k = rows // K, rows % K
    blk = C[pz[i[:, None], i[None, :]] * ku.size + pk[k[:, None], k[None, :]]]
    if sel is not None:  # c_i c_j: the block stays exactly symmetric
        blk = blk * (sel[1][:, None] * sel[1][None, :])
    return blk


def grouped_normal_matrix(groups, Mz, gz):
    """``sum_t A_t^T Mz_t A_t`` and ``sum_t A_t^T gz_t`` in group order: one small GEMM
    over frames per pair of groups (``P^2 T`` multiply-adds in all); a factored group's
    (:func:`param_groups`) rows are gathered from its ``(i, k)`` products and scaled."""
    T = Mz.shape[0]
    rows, gs = [], []
    for a, (za, ua, ba, sa) in enumerate(groups):
        row = []
        for b, (zb, ub, bb, sb) in enumerate(groups):
            if b < a:
                row.append(None)
                continue
            if b == a:
                row.append(_diagonal_block(Mz, za, ua, ba, sa))
                continue
            Mab = Mz[:, za][:, :, zb]
            if ua is not None:
                Mab = Mab * ua[:, :, None]
            if ub is not None:
                Mab = Mab * ub[:, None, :]
            Bab = (ba[:, :, None] * bb[:, None, :]).reshape(T, -1)
            na, nb_, ka, kb = len(za), len(zb), ba.shape[1], bb.shape[1]
            blk = (Mab.reshape(T, -1).T @ Bab).reshape(na, nb_, ka, kb)
            blk = blk.transpose(0, 2, 1, 3).reshape(na * ka, nb_ * kb)
            row.append(_select(_select(blk, sa, 0), sb, 1))
        rows.append(row)
        gu = gz[:, za] if ua is None else gz[:, za] * ua
        gs.append(_select(jnp.einsum("ti,tk->ik", gu, ba).reshape(-1), sa, 0))
    n = len(groups)
    full = [[rows[a][b] if b >= a else rows[b][a].T for b in range(n)] for a in range(n)]
    return jnp.block(full), jnp.concatenate(gs)


def _folded_rows(theta, data: FitData, delta):
    """Per frame: the (robust) residuals ``r`` (T, R) of the fitted joints and their
    z-space Jacobian rows ``Jx`` (T, R, nl + 1) (the live z components, then ``phi``)."""
    dim = data.dim
    world = world_of(dim)
    joints, cols, zlive = joint_selection(data)
    Zf = frame_z(theta, data, dim)
    # (T, nj, D), (T, nj, D, nl): only the fitted joints and the z columns that move them
    y, Jz = jax.vmap(lambda z: world(z, data.R_align, joints, cols))(Zf)
    n, nz = Zf.shape
    ji = np.asarray(joints)
    r, row = weighted_residuals(y, data.obs[:, ji], data.w[:, ji], data.unit, delta)
    Jz = Jz.reshape(n, -1, len(zlive))
    J_phi = jnp.einsum("trk,tk->tr", Jz, dz_dphi(theta, data, nz, zlive))
    Jx = jnp.concatenate([Jz, J_phi[..., None]], -1) * row.reshape(n, -1, 1)  # (T, R, nl+1)
    return r, Jx, zlive, joints, y.shape


def frame_scores(theta, data: FitData, delta=0.0):
    """Per-frame scores ``J_t^T r_t`` (T, P) in ``ravel_pytree`` order: frame ``t``'s
    share of the gradient (their sum over frames is ``g`` of :func:`normal_equations`
    without the priors), for the HAC covariance (:mod:`.uncertainty`)."""
    r, Jx, zlive, _, _ = _folded_rows(theta, data, delta)
    n = Jx.shape[0]
    gz = jnp.einsum("trk,tr->tk", Jx, r.reshape(n, -1))
    groups, pos = param_groups(theta, data, zlive)
    S = []
    for za, u, ba, sel in groups:
        gu = gz[:, za] if u is None else gz[:, za] * u
        S.append(_select((gu[:, :, None] * ba[:, None, :]).reshape(n, -1), sel, 1))
    S = jnp.concatenate(S, -1)
    S = jnp.pad(S, ((0, 0), (0, pos.size - S.shape[1])))
    return S[:, pos]


def _solver_order(pos_g, n_live):
    """``sord`` (solver position -> ravel index: the live parameters, then the others,
    each in ravel order) from :func:`param_groups`'s ``pos``."""
    live = pos_g < n_live
    return np.concatenate([np.flatnonzero(live), np.flatnonzero(~live)])


def group_order(theta, data: FitData):
    """Static ``(pos, n_live)`` of the solver order: the parameters that move a fitted
    joint (the first ``n_live``), then the rest (zero data rows in ``J``, only their
    priors), each in ``ravel_pytree`` order; ``pos[i]`` is the solver position of
    parameter ``i`` in ``ravel_pytree`` order (the identity when every parameter is
    live: the solver then works in ravel order, as :func:`normal_equations`)."""
    _, _, zlive = joint_selection(data)
    groups, pos_g = param_groups(theta, data, zlive)
    n_live = sum(_n_params(g) for g in groups)
    return np.argsort(_solver_order(pos_g, n_live)), n_live


def _identity(idx) -> bool:
    return bool(np.array_equal(idx, np.arange(idx.size)))


def reduced_normal_equations(theta, data: FitData, prior: Prior, delta, prior_cm=None):
    """The normal equations in solver order (:func:`group_order`), the parameters that
    move no fitted joint apart: their rows and columns of ``H`` are the priors'
    diagonal only, so the LM solves the live block and divides for the rest
    (torso-only fits: 61 of 131 parameters live).

    Returns ``(r, cost, g, H_data, h_prior)``: the (robust) residuals of the fitted
    joints only (flat, ``(T, len(joints), D)``; :func:`expand_residuals`), the total
    cost, the gradient (P,), the live block of the data-only ``J^T J`` (``n_live``
    square) and the priors' diagonal ``c^2`` (P,), in solver order: ``H`` is
    ``H_data + diag(h_prior[:n_live])`` on the live block and ``h_prior[n_live:]`` on
    the diagonal of the rest.  The same numbers as :func:`normal_equations`, rearranged
    (bitwise, and in the same order, when every parameter is live).
    ``prior_cm``: :func:`~.objective.prior_vectors` of ``theta`` and ``prior`` (they do
    not change within a solve, so a solver passes them in).
    """
    r, Jx, zlive, joints, yshape = _folded_rows(theta, data, delta)
    n = Jx.shape[0]
    # frame by frame Jx^T Jx with the transpose laid out first: XLA CPU's batched dot
    # over the middle axis of both operands took ~1.7x as long (36 GEMMs of 19 x 12)
    Mz = jnp.einsum("tkr,trl->tkl", jnp.swapaxes(Jx, 1, 2), Jx)
    gz = jnp.einsum("trk,tr->tk", Jx, r.reshape(n, -1))
    groups, pos_g = param_groups(theta, data, zlive)
    Hg, gg = grouped_normal_matrix(groups, Mz, gz)
    nl, n_dead = gg.shape[0], pos_g.size - gg.shape[0]
    sord = _solver_order(pos_g, nl)
    q = pos_g[sord[:nl]]  # group positions of the live parameters, in solver order
    H_data = Hg[q][:, q]
    c, pr = prior_terms(theta, prior, prior_cm)  # ravel order
    g = jnp.pad(gg, (0, n_dead))[pos_g] + c * pr
    cc = c * c
    if not _identity(sord):
        g, cc = g[sord], cc[sord]
    cost = jnp.sum(r**2) + jnp.sum(pr**2)
    return r, cost, g, H_data, cc


def expand_residuals(r, data: FitData):
    """The fitted joints' residuals (flat) as the flat residuals of all 13 joints (the
    others have no data: zero)."""
    joints, _, _ = joint_selection(data)
    if len(joints) == len(ALL_JOINTS):
        return r
    ji = np.asarray(joints)
    shape = data.obs.shape
    out = jnp.zeros(shape, r.dtype).at[:, ji].set(r.reshape(shape[0], len(ji), shape[2]))
    return out.reshape(-1)


def expand_matrix(H_live, pos, h_dead=None):
    """A live block in solver order (and the dead parameters' diagonal ``h_dead``, else
    zero) as the full ``P x P`` matrix in ``ravel_pytree`` order."""
    n_dead = pos.size - H_live.shape[0]
    H = jnp.pad(H_live, ((0, n_dead), (0, n_dead)))
    if h_dead is not None and n_dead:
        i = np.arange(H_live.shape[0], pos.size)
        H = H.at[i, i].set(h_dead)
    return H if _identity(pos) else H[pos][:, pos]


def normal_equations(theta, data: FitData, prior: Prior, delta):
    """Residuals and the Gauss-Newton normal equations at ``theta``.

    Returns ``(r_data, cost, g, H, H_data)``: the (robust) data residuals (flat, all 13
    joints), the total cost (data + priors), the gradient ``J^T r``, the Gauss-Newton
    matrix ``J^T J`` and its data-only part (for the covariance), all in ``ravel_pytree``
    order of ``theta`` (:func:`reduced_normal_equations`, expanded).
    """
    r, cost, g, Hd, cc = reduced_normal_equations(theta, data, prior, delta)
    pos, nl = group_order(theta, data)
    r = expand_residuals(r, data)
    H = expand_matrix(Hd + jnp.diag(cc[:nl]), pos, cc[nl:])
    return r, cost, g[pos], H, expand_matrix(Hd, pos)
