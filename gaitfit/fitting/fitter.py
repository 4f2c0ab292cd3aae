"""Inverse fit of the thesis's walker to a :class:`~gaitfit.Trajectory` by least squares.

The forward model is :func:`gaitfit.model.body_joints` (torso circles about Cm, Table 2
rotations, Table 3 limbs) placed in the data's frame:

- 3D data: ``x_world(t) = A @ R_heading(theta(t)) @ (L * (body_joints(phi(t)) + osc(phi)))
  + P(t)`` with ``A`` the detected up/lateral alignment times a fitted small tilt, a
  heading ``theta(t)`` and a Cm path ``P(t)`` that are cubic B-splines in time (so curved
  and start/stop walks work, and treadmill walks have a constant ``P``), ``L`` the torso
  length in data units, and ``osc`` a small whole-body oscillation (vertical bounce at
  twice the gait frequency, lateral sway and forward surge), a nuisance the thesis's
  model lacks but real walkers have.
- 2D data: orthographic camera with unknown azimuth, elevation, scale ``L`` (px per torso)
  and a B-spline image path; image y points down.
- ``phi(t) = phase + t / period``.

Unknowns: widths (log), rotation amplitudes (x, y, z for shoulders and hips, signed),
period (log), phase, the limb Fourier coefficients, segment lengths (log), head offset,
torso length/scale (log), pose, path and heading.  Missing values (NaN) are masked.
Solver: a jitted Levenberg-Marquardt (:func:`_lm`) on normal equations that are folded
through the per-frame vector ``z`` (:func:`_normal_equations`); optimistix's
Levenberg-Marquardt on the same residual is the alternative (``FitOptions(solver=
"optimistix")``) and the cross-check.  Chosen by measurement (``benchmarks/fit.py``, same
residual and start, one core): ours ~35-70x faster than optimistix LM, ~50-69x scipy's LM
with a finite-difference Jacobian, ~24-34x scipy with a jitted ``jacfwd`` Jacobian.  Only
the observed joints' kinematics and the parameters that move them enter the normal
equations (a torso-marker fit does not pay for the limbs).  A pseudo-Huber
robust loss after a first least-squares pass, and multi-start over the discrete
ambiguities of 2D data.  Batches of same-shape fits: :func:`_lm_many`.

Uncertainty: ``cov = s^2 (J^T J)^-1`` from the *data* rows only (the weak priors that
steady the limb parameters are left out, so they never make an index look identified),
with ``s^2`` the residual variance inflated by the residuals' lag-1 autocorrelation (model
misfit on real data is correlated in time); standard errors of Cm, torsion ratio and
shoulder/hip ratio by the delta method.  An index whose standard error shows that the
data cannot pin it down comes back ``None`` with a warning; so does the constant hip
pitch where it is near-degenerate with the body tilt and the residuals show systematic
misfit (:func:`_hip_pitch_unidentified`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
from jax.flatten_util import ravel_pytree
from scipy.interpolate import BSpline

from ..core.bodyframe import body_axis, estimate_period, up_vector
from ..core.params import WalkerParams, table3_limb_coeffs
from ..core.rotations import matmul3, matvec3, rot_y, rot_z, tilt, tilt_np
from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError, GaitfitWarning
from ..indices import cutting_torsion_index
from ..model.camera import view_basis
from ..model.kinematics import ALL_JOINTS, NZ_LOCAL, live_columns, local_joints_and_jacobian
from ..model.walker import body_joints

__all__ = ["fit", "FitResult", "FitOptions"]

_TWO_PI = 2.0 * np.pi
_J = JOINT_INDEX
_MAX_FRAMES = 2048
_BUCKETS = (64, 128, 256, 384, 512, 768, 1024, 1536, 2048)


@dataclass(frozen=True)
class FitOptions:
    """Fitting options (static).

    Attributes:
        robust: refit with a pseudo-Huber loss (scale 3 x the robust residual SD).
        max_steps: Levenberg-Marquardt iteration cap per stage.
        knot_cycles: B-spline knot spacing of the path and heading, in gait cycles.
        max_knot_intervals: cap on the number of spline intervals (long recordings).
            A 3D walker whose heading turns more than 10 deg per cycle gets knots every
            cycle (at most) and twice the cap (``_knot_intervals``).
        prior_weight: strength of the weak priors on limb/segment parameters.
        n_harmonics: limb Fourier harmonics fitted (<= 3).
    """

    robust: bool = True
    max_steps: int = 200
    solver: str = "lm"
    knot_cycles: float = 2.0
    max_knot_intervals: int = 5
    prior_weight: float = 0.05
    n_harmonics: int = 3
    rtol: float = 1e-8
    atol: float = 1e-8


@dataclass
class FitResult:
    """Result of :func:`fit`.

    ``params`` is the fitted :class:`WalkerParams` (torso units); ``indices`` maps names to
    ``{"value": float|None, "stderr": float|None}``; rotations are nested per axis.
    """

    params: WalkerParams
    indices: dict
    covariance: np.ndarray
    rms_residual: float
    units: str
    frames: int
    iterations: int
    converged: bool
    warnings: list[str] = field(default_factory=list)
    dim: int = 3
    extra: dict = field(default_factory=dict)
    predicted: np.ndarray | None = None

    def to_json(self, input_name: str | None = None) -> dict:
        """The result JSON of DESIGN.md."""
        d = {"input": input_name}
        for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s", "cutting_torsion_deg"):
            d[k] = self.indices[k]
        d["shoulder_rotation_deg"] = self.indices["shoulder_rotation_deg"]
        d["hip_rotation_deg"] = self.indices["hip_rotation_deg"]
        d["fit"] = {
            "converged": bool(self.converged),
            "rms_residual": float(self.rms_residual),
            "units": self.units,
            "frames": int(self.frames),
            "iterations": int(self.iterations),
        }
        d["warnings"] = list(self.warnings)
        return d


# ---------------------------------------------------------------------------------------
# basis and data preparation (numpy, outside jit)
def _bspline_basis(t: np.ndarray, n_intervals: int) -> np.ndarray:
    t0, t1 = float(t.min()), float(t.max())
    if t1 <= t0:
        t1 = t0 + 1.0
    k = 3
    inner = np.linspace(t0, t1, n_intervals + 1)
    knots = np.concatenate([[t0] * k, inner, [t1] * k])
    tt = np.clip(t, t0, t1)
    B = BSpline.design_matrix(tt, knots, k).toarray()
    return B


def _bucket(n: int) -> int:
    for b in _BUCKETS:
        if n <= b:
            return b
    return int(math.ceil(n / 256) * 256)


# ---------------------------------------------------------------------------------------
# the forward model of the fit (pure JAX)
def _walker(theta) -> WalkerParams:
    """The fitted walker (concrete values: numpy, no kernels to compile)."""
    return WalkerParams(
        shoulder_width=np.exp(theta["log_s"]),
        hip_width=np.exp(theta["log_h"]),
        shoulder_rotation_deg=theta["rot_s"],
        hip_rotation_deg=theta["rot_h"],
        step=1.2,
        period_s=np.exp(theta["log_T"]),
        phase=theta["phase"],
        bounce=0.0,
        limb_deg=theta["limb"],
        segment_lengths=np.exp(theta["log_seg"]),
        head_offset=theta["head"],
        torso_length=np.exp(theta["log_L"]),
    )


def _osc(theta, phi):
    """Whole-body oscillation (torso units, body axes): sway at f, surge/bounce at 2f."""
    c = theta["osc"]  # (3, 4): rows x, y, z; cols cos f, sin f, cos 2f, sin 2f
    basis = jnp.stack(
        [
            jnp.cos(_TWO_PI * phi),
            jnp.sin(_TWO_PI * phi),
            jnp.cos(2 * _TWO_PI * phi),
            jnp.sin(2 * _TWO_PI * phi),
        ],
        -1,
    )
    return basis @ c.T


# Per-frame quantities z (the fitted parameters act on the joints only through these):
# 0-2 shoulder (roll, yaw, pitch) rad | 3-5 hip | 6-21 limb (8 x (x, z)) rad | 22 s | 23 h
# 24-27 segments | 28-29 head | 30-32 osc | 33 scale L | 3D: 34 heading, 35-36 tilt,
# 37-39 path ; 2D: 34 azimuth deg, 35 elevation deg, 36-37 image path
_NZ = {3: 40, 2: 38}


def _frame_z(theta, data, dim):
    """(T, nz) per-frame quantities from the parameter PyTree (cheap, vectorised)."""
    t = data["t"]
    n = t.shape[0]
    phi = theta["phase"] + t / jnp.exp(theta["log_T"])
    sn, cs = jnp.sin(_TWO_PI * phi), jnp.cos(_TWO_PI * phi)
    rs, rh = jnp.deg2rad(theta["rot_s"]), jnp.deg2rad(theta["rot_h"])
    # time courses of model.rotation_angles (kept in step with it by tests/test_fit.py)
    sh = jnp.stack([-rs[0] * sn, -rs[1] * cs, rs[2] * sn**2], -1)
    hp = jnp.stack([rh[0] * sn, rh[1] * cs, rh[2] * jnp.ones_like(phi)], -1)
    c = theta["limb"]
    k_max = (c.shape[-1] - 1) // 2
    ks = jnp.arange(1, k_max + 1)
    ang = _TWO_PI * phi[:, None] * ks[None, :]
    basis = jnp.concatenate(
        [jnp.ones((n, 1)), jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1).reshape(n, -1)], -1
    )
    limb = jnp.deg2rad(basis @ c.reshape(16, -1).T)  # (T, 16) in (segment, axis) order

    def rep(x):
        x = jnp.atleast_1d(x)
        return jnp.broadcast_to(x, (n, x.shape[0]))

    cols = [
        sh,
        hp,
        limb,
        rep(jnp.exp(theta["log_s"])),
        rep(jnp.exp(theta["log_h"])),
        rep(jnp.exp(theta["log_seg"])),
        rep(theta["head"]),
        _osc(theta, phi),
        rep(jnp.exp(theta["log_L"])),
    ]
    if dim == 3:
        cols += [(data["B"] @ theta["heading"])[:, None], rep(theta["tilt"])]
        cols += [data["B"] @ theta["path"]]
    else:
        cols += [rep(theta["az"]), rep(theta["el"]), data["B"] @ theta["path"]]
    return jnp.concatenate(cols, -1)


def _world3(z, R_align, joints=ALL_JOINTS, cols=None):
    """One frame, 3D: joints in data axes and ``d joints / d z`` (13, 3, 40).

    ``joints`` and ``cols`` (static; local z columns, default all 30) restrict the
    output to those joints and to the columns ``cols + (30..39)``."""
    X, Jl = local_joints_and_jacobian(z, joints, cols)
    nj = len(joints)
    osc, L = z[30:33], z[33]
    Xo = X + osc[None, :]
    M = matmul3(matmul3(R_align, tilt(z[35], z[36])), rot_y(z[34]))
    W = jnp.sum(M[None] * (L * Xo)[:, None, :], -1)  # (13, 3) before path
    # M @ Jl as three broadcast terms: XLA fuses them (a batched 3x3 dot does not)
    Jw_local = (M[None, :, 0, None] * Jl[:, 0:1] + M[None, :, 1, None] * Jl[:, 1:2]) + M[
        None, :, 2, None
    ] * Jl[:, 2:3]
    Jw_local = Jw_local * L  # (nj, 3, len(cols))
    J_osc = jnp.broadcast_to((M * L)[None], (nj, 3, 3))
    J_L = jnp.sum(M[None] * Xo[:, None, :], -1)[..., None]
    w_head = matvec3(matmul3(R_align, tilt(z[35], z[36])), jnp.array([0.0, 1.0, 0.0]))
    w_ax = matvec3(matmul3(R_align, rot_z(z[36])), jnp.array([1.0, 0.0, 0.0]))
    w_az = R_align[:, 2]
    J_rot = jnp.stack([jnp.cross(w, W) for w in (w_head, w_ax, w_az)], -1)
    J_path = jnp.broadcast_to(jnp.eye(3)[None], (nj, 3, 3))
    J = jnp.concatenate([Jw_local, J_osc, J_L, J_rot, J_path], -1)
    return W + z[37:40][None, :], J


def _world2(z, R_align, joints=ALL_JOINTS, cols=None):
    """One frame, 2D image (y down): joints and ``d joints / d z`` (13, 2, 38)
    (``joints``, ``cols``: as :func:`_world3`)."""
    del R_align
    X, Jl = local_joints_and_jacobian(z, joints, cols)
    nj = len(joints)
    osc, L = z[30:33], z[33]
    Xo = X + osc[None, :]
    (_, right, up), (_, dr_az, du_az), (_, dr_el, du_el) = (
        view_basis(z[34], z[35]),
        jax.jacfwd(lambda a: view_basis(a, z[35]))(z[34]),
        jax.jacfwd(lambda e: view_basis(z[34], e))(z[35]),
    )
    P = jnp.stack([right, -up])  # (2, 3)
    U = L * jnp.sum(P[None] * Xo[:, None, :], -1)  # (13, 2)
    J_local = jnp.einsum("ij,njk->nik", P, Jl) * L
    J_osc = jnp.broadcast_to((P * L)[None], (nj, 2, 3))
    J_L = jnp.sum(P[None] * Xo[:, None, :], -1)[..., None]
    J_az = (L * jnp.stack([Xo @ dr_az, -(Xo @ du_az)], -1))[..., None]
    J_el = (L * jnp.stack([Xo @ dr_el, -(Xo @ du_el)], -1))[..., None]
    J_path = jnp.broadcast_to(jnp.eye(2)[None], (nj, 2, 2))
    J = jnp.concatenate([J_local, J_osc, J_L, J_az, J_el, J_path], -1)
    return U + z[36:38][None, :], J


def _make_G(world):
    """Vectorised frame model with a JVP from the analytic per-frame Jacobian.

    optimistix materialises the Jacobian by vmapping this JVP over the parameter basis;
    the per-frame Jacobian does not depend on the tangent, so it is computed once per
    evaluation and each tangent costs one small contraction.
    """

    @jax.custom_jvp
    def G(Z, R_align):
        return jax.vmap(lambda z: world(z, R_align)[0])(Z)

    @G.defjvp
    def G_jvp(primals, tangents):
        Z, R_align = primals
        dZ, _ = tangents
        y, Jz = jax.vmap(lambda z: world(z, R_align))(Z)
        return y, jnp.einsum("tjdk,tk->tjd", Jz, dZ)

    return G


_G3 = _make_G(_world3)
_G2 = _make_G(_world2)


def _predict(theta, data):
    dim = data["obs"].shape[-1]
    Z = _frame_z(theta, data, dim)
    G = _G3 if dim == 3 else _G2
    return G(Z, data["R_align"])


def _phase_terms(theta, t):
    """Gait phase and the phase-dependent bases used by :func:`_frame_z`."""
    phi = theta["phase"] + t / jnp.exp(theta["log_T"])
    k_max = (theta["limb"].shape[-1] - 1) // 2
    ks = jnp.arange(1, k_max + 1)
    ang = _TWO_PI * phi[:, None] * ks[None, :]
    n = t.shape[0]
    basis = jnp.concatenate(
        [jnp.ones((n, 1)), jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1).reshape(n, -1)], -1
    )
    dbasis = jnp.concatenate(
        [
            jnp.zeros((n, 1)),
            jnp.stack([-_TWO_PI * ks * jnp.sin(ang), _TWO_PI * ks * jnp.cos(ang)], -1).reshape(
                n, -1
            ),
        ],
        -1,
    )
    w = _TWO_PI * phi
    b4 = jnp.stack([jnp.cos(w), jnp.sin(w), jnp.cos(2 * w), jnp.sin(2 * w)], -1)
    db4 = _TWO_PI * jnp.stack(
        [-jnp.sin(w), jnp.cos(w), -2 * jnp.sin(2 * w), 2 * jnp.cos(2 * w)], -1
    )
    return phi, basis, dbasis, b4, db4


def _predict_and_jac(theta, data):
    """Predicted joints (T, 13, D) and their Jacobian (T, 13, D, P) w.r.t. the flat
    parameter vector (``ravel_pytree`` order: sorted keys, each leaf raveled).

    The per-frame Jacobian ``dg/dz`` is analytic (:mod:`gaitfit._kinematics`) and the
    map from parameters to ``z`` is written down block by block (it is linear in most
    parameters), so no tangent is pushed through the model.
    """
    dim = data["obs"].shape[-1]
    world = _world3 if dim == 3 else _world2
    t = data["t"]
    Z = _frame_z(theta, data, dim)
    y, Jz = jax.vmap(lambda z: world(z, data["R_align"]))(Z)  # (T,13,D), (T,13,D,nz)
    d2r = jnp.pi / 180.0
    phi, basis, _, b4, _ = _phase_terms(theta, t)
    sn, cs = jnp.sin(_TWO_PI * phi), jnp.cos(_TWO_PI * phi)
    J_phi = jnp.einsum("tjdk,tk->tjd", Jz, _dz_dphi(theta, data, Z.shape[1]))
    T_per = jnp.exp(theta["log_T"])
    B = data["B"]
    blocks = {}
    blocks["head"] = Jz[..., 28:30]
    blocks["limb"] = d2r * jnp.einsum("tjdm,tk->tjdmk", Jz[..., 6:22], basis).reshape(
        Jz.shape[:3] + (-1,)
    )
    blocks["log_L"] = (Jz[..., 33] * jnp.exp(theta["log_L"]))[..., None]
    blocks["log_T"] = (J_phi * (-t / T_per)[:, None, None])[..., None]
    blocks["log_h"] = (Jz[..., 23] * jnp.exp(theta["log_h"]))[..., None]
    blocks["log_s"] = (Jz[..., 22] * jnp.exp(theta["log_s"]))[..., None]
    blocks["log_seg"] = Jz[..., 24:28] * jnp.exp(theta["log_seg"])
    blocks["osc"] = jnp.einsum("tjda,tk->tjdak", Jz[..., 30:33], b4).reshape(Jz.shape[:3] + (-1,))
    blocks["phase"] = J_phi[..., None]
    blocks["rot_h"] = (
        d2r * Jz[..., 3:6] * jnp.stack([sn, cs, jnp.ones_like(sn)], -1)[:, None, None, :]
    )
    blocks["rot_s"] = d2r * Jz[..., 0:3] * jnp.stack([-sn, -cs, sn**2], -1)[:, None, None, :]
    if dim == 3:
        blocks["heading"] = Jz[..., 34][..., None] * B[:, None, None, :]
        blocks["tilt"] = Jz[..., 35:37]
        blocks["path"] = jnp.einsum("tk,tjdc->tjdkc", B, Jz[..., 37:40]).reshape(
            Jz.shape[:3] + (-1,)
        )
    else:
        blocks["az"] = Jz[..., 34:35]
        blocks["el"] = Jz[..., 35:36]
        blocks["path"] = jnp.einsum("tk,tjdc->tjdkc", B, Jz[..., 36:38]).reshape(
            Jz.shape[:3] + (-1,)
        )
    J = jnp.concatenate([blocks[k] for k in sorted(theta)], -1)
    return y, J


#: prior standard deviations (parameter units; scaled by ``prior["w"]``), shared by
#: :func:`_prior_residuals` and :func:`_add_prior`.  ``tilt``: sd 3 rad, a regulariser
#: only: the up is aligned with the nearest coordinate axis, so data in an arbitrary
#: orientation need tilts of up to 55 deg, and the former 0.5 rad (which scales with the
#: data, as every prior here) pulled them and, through the near-degenerate hip pitch
#: (:func:`_hip_pitch_unidentified`), biased the hip pitch of rotated synthetic walkers
#: by 2-6 stderr.
_PRIOR_SD = {
    "limb": 30.0,
    "log_seg": 0.3,
    "head": 0.3,
    "osc": 0.3,
    "tilt": 3.0,
    "log_s": 0.5,
    "log_h": 0.5,
}


def _prior_residuals(theta, prior):
    w, sd = prior["w"], _PRIOR_SD
    r_limb = (theta["limb"] - prior["limb"]) / sd["limb"] * prior["limb_scale"]
    r_seg = (theta["log_seg"] - prior["log_seg"]) / sd["log_seg"]
    r_head = (theta["head"] - prior["head"]) / sd["head"]
    r_osc = theta["osc"].reshape(-1) / sd["osc"]
    r_tilt = theta["tilt"] / sd["tilt"] if "tilt" in theta else jnp.zeros(0)
    r_wid = jnp.stack(
        [
            (theta["log_s"] - prior["log_s"]) / sd["log_s"],
            (theta["log_h"] - prior["log_h"]) / sd["log_h"],
        ]
    )
    return w * jnp.concatenate([r_limb.reshape(-1), r_seg, r_head, r_osc, r_tilt, r_wid])


def _pseudo_huber(r, delta):
    # residual whose square is 2 * delta^2 (sqrt(1 + (r/delta)^2) - 1)
    a = r / delta
    return jnp.sign(r) * delta * jnp.sqrt(2.0 * (jnp.sqrt(1.0 + a * a) - 1.0) + 1e-300)


def _data_residuals(theta, data):
    pred = _predict(theta, data)
    r = (pred - data["obs"]) * data["w"][..., None] / data["unit"]
    return r.reshape(-1)


def _residuals(theta, args):
    data, prior, delta = args
    r = _data_residuals(theta, data)
    r = jnp.where(delta > 0, _pseudo_huber(r, jnp.maximum(delta, 1e-12)), r)
    return jnp.concatenate([r, _prior_residuals(theta, prior)])


_LINEAR_SOLVERS = {"qr": lx.QR, "normal": lambda: lx.Normal(lx.Cholesky())}


def _pseudo_huber_and_slope(r, delta):
    a = r / delta
    q = jnp.sqrt(1.0 + a * a)
    v = jnp.sqrt(2.0 * (q - 1.0) + 1e-300)
    rr = jnp.sign(r) * delta * v
    # d rr / d r = a / (q v) * sign(r) ... = 1 / (q * sqrt(2 (q-1)) / |a|); -> 1 at r = 0
    slope = jnp.where(jnp.abs(a) < 1e-6, 1.0, jnp.abs(a) / (q * jnp.maximum(v, 1e-300)))
    return rr, slope


def _param_groups(theta, data, zlive=None):
    """How the flat parameters enter the per-frame vector ``z``, grouped by time basis.

    Every parameter moves exactly one component of ``z`` (or of the gait phase ``phi``,
    kept as a virtual component ``nz``) with a per-frame coefficient that factorises as
    ``u[t, i] * basis[t, k]``: the limb coefficients share the Fourier basis, the path and
    heading coefficients the B-spline basis, the oscillation its 4 terms, phase and
    ``log_T`` act on ``phi`` (basis ``1, -t/T``), and the remaining scalars each have
    their own coefficient ``u`` (basis 1).  Returns ``(groups, pos)``: a list of
    ``(z_index (n,), u (T, n) or None, basis (T, K))``, whose parameters are ordered
    ``(i, k)`` group after group, and ``pos`` (P,), the position in that order of each
    parameter in ``ravel_pytree`` order (sorted keys, each leaf raveled).

    ``zlive`` (static, default all): the z components that move a fitted joint
    (:func:`_joint_selection`); the returned ``z_index`` are positions in ``zlive``
    (``len(zlive)`` for ``phi``), and parameters of the other components, whose
    data-only rows of ``J`` are zero, are left out of the groups and placed after them
    in ``pos``.
    """
    dim = data["obs"].shape[-1]
    nz = _NZ[dim]
    t = data["t"]
    n = t.shape[0]
    d2r = jnp.pi / 180.0
    phi, basis, _, b4, _ = _phase_terms(theta, t)
    sn, cs = jnp.sin(_TWO_PI * phi), jnp.cos(_TWO_PI * phi)
    B = data["B"]
    nb, kl = B.shape[1], basis.shape[1]
    one = jnp.ones(n)
    path0 = 37 if dim == 3 else 36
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
            groups.append((zl, None if u is None else u[:, np.flatnonzero(m)], bas))
            order.extend(int(i) for i in idx[m].reshape(-1))

    # limb (8, 2, kl): z = 6 + (2 m + a), parameter (i, k) is already ravel order
    add(6 + np.arange(16), None, d2r * basis, offset["limb"] + np.arange(16 * kl))
    # path (nb, dim): parameter (i = axis c, k = knot) is ravel index k * dim + c
    add(
        path0 + np.arange(dim),
        None,
        B,
        offset["path"] + np.arange(nb)[None, :] * dim + np.arange(dim)[:, None],
    )
    if dim == 3:
        add([34], None, B, offset["heading"] + np.arange(nb))
    add(30 + np.arange(3), None, b4, offset["osc"] + np.arange(12))  # osc (3, 4)
    add(
        [nz],
        None,
        jnp.stack([one, -t / jnp.exp(theta["log_T"])], -1),
        [offset["phase"], offset["log_T"]],
    )
    # scalars: (key, element) -> z, u(t)
    sc = [
        ("rot_s", 0, 0, -d2r * sn),
        ("rot_s", 1, 1, -d2r * cs),
        ("rot_s", 2, 2, d2r * sn**2),
        ("rot_h", 0, 3, d2r * sn),
        ("rot_h", 1, 4, d2r * cs),
        ("rot_h", 2, 5, d2r * one),
        ("log_s", 0, 22, one * jnp.exp(theta["log_s"])),
        ("log_h", 0, 23, one * jnp.exp(theta["log_h"])),
    ]
    sc += [("log_seg", i, 24 + i, one * jnp.exp(theta["log_seg"][i])) for i in range(4)]
    sc += [("head", 0, 28, one), ("head", 1, 29, one)]
    sc += [("log_L", 0, 33, one * jnp.exp(theta["log_L"]))]
    if dim == 3:
        sc += [("tilt", 0, 35, one), ("tilt", 1, 36, one)]
    else:
        sc += [("az", 0, 34, one), ("el", 0, 35, one)]
    add(
        [z for _, _, z, _ in sc],
        jnp.stack([u for *_, u in sc], -1),
        one[:, None],
        [offset[k] + i for k, i, _, _ in sc],
    )
    order = np.asarray(order + dead)
    assert np.array_equal(np.sort(order), np.arange(o)), "parameter groups miss a leaf"
    pos = np.empty(o, dtype=int)
    pos[order] = np.arange(o)
    return groups, pos


def _grouped_normal_matrix(groups, Mz, gz):
    """``sum_t A_t^T Mz_t A_t`` and ``sum_t A_t^T gz_t`` in group order: one small GEMM
    over frames per pair of groups (``P^2 T`` multiply-adds in all)."""
    T = Mz.shape[0]
    us = [jnp.ones((T, len(z))) if u is None else u for z, u, _ in groups]
    rows, gs = [], []
    for a, (za, _, ba) in enumerate(groups):
        row = []
        for b, (zb, _, bb) in enumerate(groups):
            if b < a:
                row.append(None)
                continue
            Mab = Mz[:, za][:, :, zb] * us[a][:, :, None] * us[b][:, None, :]
            Bab = (ba[:, :, None] * bb[:, None, :]).reshape(T, -1)
            na, nb_, ka, kb = len(za), len(zb), ba.shape[1], bb.shape[1]
            blk = (Mab.reshape(T, -1).T @ Bab).reshape(na, nb_, ka, kb)
            row.append(blk.transpose(0, 2, 1, 3).reshape(na * ka, nb_ * kb))
        rows.append(row)
        gs.append(jnp.einsum("ti,tk->ik", gz[:, za] * us[a], ba).reshape(-1))
    n = len(groups)
    full = [[rows[a][b] if b >= a else rows[b][a].T for b in range(n)] for a in range(n)]
    return jnp.block(full), jnp.concatenate(gs)


def _weighted_residuals(y, data, delta):
    """Weighted data residuals (flat; pseudo-Huber transformed when ``delta > 0``) and
    the factor (shape of ``y``) that turns ``d y`` into ``d residual`` row by row."""
    wt = (data["w"] / data["unit"])[..., None]
    r = ((y - data["obs"]) * wt).reshape(-1)
    rr, slope = _pseudo_huber_and_slope(r, jnp.maximum(delta, 1e-12))
    robust = delta > 0
    row = jnp.broadcast_to(wt, y.shape)
    row = jnp.where(robust, row * slope.reshape(y.shape), row)
    return jnp.where(robust, rr, r), row


def _normal_equations(theta, data, prior, delta):
    """Residuals and the Gauss-Newton normal equations at ``theta``.

    Returns ``(r_data, cost, g, H, H_data)``: the (robust) data residuals, the total cost
    (data + priors), the gradient ``J^T r``, the Gauss-Newton matrix ``J^T J`` and its
    data-only part (for the covariance).

    The parameters act on the joints only through the per-frame vector ``z``
    (``J_t = Jz_t A_t``), so ``J^T J = sum_t A_t^T (Jz_t^T Jz_t) A_t``: the 39 residual
    rows of a frame are first folded into the 41 x 41 matrix ``Jz_t^T Jz_t``, and each
    parameter touches one component of ``z`` through a shared time basis
    (:func:`_param_groups`).  That is ~15x fewer operations than forming the (T*39, P)
    Jacobian and its Gram matrix (:func:`_normal_equations_dense`, kept as the
    reference in the tests).
    """
    dim = data["obs"].shape[-1]
    world = _world3 if dim == 3 else _world2
    joints, cols, zlive = _joint_selection(data)
    Z = _frame_z(theta, data, dim)
    # (T, nj, D), (T, nj, D, nl): only the fitted joints and the z columns that move them
    y, Jz = jax.vmap(lambda z: world(z, data["R_align"], joints, cols))(Z)
    n, nz = Z.shape
    ji = np.asarray(joints)
    sel = {k: data[k][:, ji] for k in ("obs", "w")} | {"unit": data["unit"]}
    r, row = _weighted_residuals(y, sel, delta)
    Jz = Jz.reshape(n, -1, len(zlive))
    J_phi = jnp.einsum("trk,tk->tr", Jz, _dz_dphi(theta, data, nz)[:, zlive])
    Jx = jnp.concatenate([Jz, J_phi[..., None]], -1) * row.reshape(n, -1, 1)  # (T, R, nl+1)
    Mz = jnp.einsum("trk,trl->tkl", Jx, Jx)
    gz = jnp.einsum("trk,tr->tk", Jx, r.reshape(n, -1))
    groups, pos = _param_groups(theta, data, zlive)
    Hg, gg = _grouped_normal_matrix(groups, Mz, gz)
    n_dead = pos.size - gg.shape[0]  # parameters that move no fitted joint: zero rows
    Hg, gg = jnp.pad(Hg, ((0, n_dead), (0, n_dead))), jnp.pad(gg, (0, n_dead))
    H_data, g = Hg[pos][:, pos], gg[pos]
    if len(joints) < len(ALL_JOINTS):  # the other joints have no data: zero residuals
        r = jnp.zeros(data["obs"].shape, r.dtype).at[:, ji].set(r.reshape(y.shape))
        r = r.reshape(-1)
    H, g, pr = _add_prior(theta, prior, H_data, g)
    cost = jnp.sum(r**2) + jnp.sum(pr**2)
    return r, cost, g, H, H_data


@dataclass(frozen=True)
class _Joints:
    """A static set of joint indices (a pytree without leaves: it is part of the
    compiled function's key, so the kinematics are traced for these joints only)."""

    idx: tuple[int, ...]

    def __iter__(self):
        return iter(self.idx)

    def __len__(self):
        return len(self.idx)


jax.tree_util.register_static(_Joints)


def _joint_selection(data):
    """Static ``(joints, cols, zlive)``: the fitted joints (``data["jsel"]``, else all),
    the local z columns that move them and the z components (of ``_NZ[dim]``) that do."""
    dim = data["obs"].shape[-1]
    joints = tuple(data["jsel"]) if "jsel" in data else ALL_JOINTS
    cols = live_columns(joints)
    return joints, cols, np.asarray(cols + tuple(range(NZ_LOCAL, _NZ[dim])))


def _add_prior(theta, prior, H, g):
    """Add the weak priors' Gauss-Newton terms.  Each prior residual of
    :func:`_prior_residuals` is ``c * (param - mean)`` for one parameter (and each
    parameter has at most one), so ``Jp`` is the diagonal ``c``: written down per leaf
    in ravel order (no Jacobian is formed).  Returns ``(H, g, residuals)``."""
    w, sd = prior["w"], _PRIOR_SD
    coef = {"limb": w * prior["limb_scale"] / sd["limb"]}
    for k in ("log_seg", "head", "osc", "tilt", "log_s", "log_h"):
        if k in theta:
            coef[k] = w * jnp.ones_like(theta[k]) / sd[k]
    mean = {k: prior[k] for k in ("limb", "log_seg", "head", "log_s", "log_h")}
    c_all, r_all = [], []
    for k in sorted(theta):
        v = jnp.reshape(theta[k], -1)
        if coef.get(k) is None:
            c_all.append(jnp.zeros_like(v))
            r_all.append(jnp.zeros_like(v))
        else:
            c = jnp.reshape(coef[k], -1)
            m = jnp.reshape(mean[k], -1) if k in mean else 0.0
            c_all.append(c)
            r_all.append(c * (v - m))
    c, pr = jnp.concatenate(c_all), jnp.concatenate(r_all)
    return H + jnp.diag(c * c), g + c * pr, pr


def _dz_dphi(theta, data, nz):
    """``d z / d phi`` (T, nz): torso angles, limb angles and the oscillation."""
    t = data["t"]
    d2r = jnp.pi / 180.0
    phi, _, dbasis, _, db4 = _phase_terms(theta, t)
    sn, cs = jnp.sin(_TWO_PI * phi), jnp.cos(_TWO_PI * phi)
    dsn, dcs = _TWO_PI * cs, -_TWO_PI * sn
    rs, rh = theta["rot_s"], theta["rot_h"]
    dz = jnp.zeros((t.shape[0], nz))
    dz = dz.at[:, 0:3].set(d2r * jnp.stack([-rs[0] * dsn, -rs[1] * dcs, rs[2] * 2 * sn * dsn], -1))
    dz = dz.at[:, 3:5].set(d2r * jnp.stack([rh[0] * dsn, rh[1] * dcs], -1))
    dz = dz.at[:, 6:22].set(d2r * (dbasis @ theta["limb"].reshape(16, -1).T))
    return dz.at[:, 30:33].set(db4 @ theta["osc"].T)


def _normal_equations_dense(theta, data, prior, delta):
    """Residuals and the Gauss-Newton normal equations at ``theta``.

    Returns ``(r_data, cost, g, H, H_data)``: the (robust) data residuals, the total cost
    (data + priors), the gradient ``J^T r``, the Gauss-Newton matrix ``J^T J`` and its
    data-only part (for the covariance), from the full (T*13*D, P) Jacobian of
    :func:`_predict_and_jac`: the reference for :func:`_normal_equations`.
    """
    y, Jy = _predict_and_jac(theta, data)
    r, row = _weighted_residuals(y, data, delta)
    J = Jy.reshape(r.shape[0], -1) * row.reshape(-1, 1)
    H_data = J.T @ J
    g = J.T @ r
    flat, unravel = ravel_pytree(theta)
    pr = _prior_residuals(theta, prior)
    Jp = jax.jacfwd(lambda x: _prior_residuals(unravel(x), prior))(flat)
    H = H_data + Jp.T @ Jp
    g = g + Jp.T @ pr
    cost = jnp.sum(r**2) + jnp.sum(pr**2)
    return r, cost, g, H, H_data


#: initial damping (relative to diag(J^T J)).  1e-3 held the near-degenerate directions
#: (variance inflation ~1e4, e.g. hip pitch vs tilt) back by ~10x per step, so the last
#: few steps converged linearly; 1e-4 measured: batch trials 6.7 -> 5.1 steps, synthetic
#: 3D/2D fits 1-3 fewer, the nine real files the same total (scripts as in
#: benchmarks/README.md), the same optima (indices agree to 1e-7).
_LAMBDA0 = 1e-4


def _lm_state0(x0, n_d):
    """Levenberg-Marquardt state before the first (zero) step at ``x0``."""
    p = x0.shape[0]
    zeros_pp = jnp.zeros((p, p), x0.dtype)
    return (
        x0,
        jnp.zeros(n_d, x0.dtype),
        jnp.zeros(p, x0.dtype),
        zeros_pp,
        zeros_pp,
        jnp.asarray(jnp.inf, x0.dtype),
        jnp.asarray(_LAMBDA0, x0.dtype),
        jnp.asarray(2.0, x0.dtype),
        jnp.asarray(0),
        jnp.asarray(False),
    )


def _lm_iter(s, ne, rtol, atol):
    """One Levenberg-Marquardt iteration (Nielsen's damping update) on the state ``s``;
    ``ne(x)`` returns :func:`_normal_equations` at the flat point ``x``."""
    x, r, g, H, Hd, cost, lam, nu, it, _ = s
    d = jnp.maximum(jnp.diag(H), 1e-12 * jnp.max(jnp.diag(H)) + 1e-300)
    L = jnp.linalg.cholesky(H + lam * jnp.diag(d))
    step = -jax.scipy.linalg.cho_solve((L, True), g)
    step = jnp.where(jnp.all(jnp.isfinite(step)), step, jnp.zeros_like(step))
    x_new = x + step
    r_new, cost_new, g_new, H_new, Hd_new = ne(x_new)
    pred = -(2.0 * step @ g + step @ (H @ step))
    rho = (cost - cost_new) / jnp.maximum(pred, 1e-300)
    ok = jnp.isfinite(cost_new) & (cost_new < cost)
    lam_new = jnp.where(ok, lam * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), lam * nu)
    nu_new = jnp.where(ok, 2.0, 2.0 * nu)
    small_step = jnp.linalg.norm(step) <= rtol * (jnp.linalg.norm(x) + rtol)
    small_gain = ok & ((cost - cost_new) <= atol * jnp.maximum(cost, 1e-300))
    done = (it > 0) & (small_step | small_gain | (lam_new > 1e16))
    lam_new = jnp.where(it == 0, lam, lam_new)

    def pick(a, b):
        return jnp.where(ok, a, b)

    return (
        pick(x_new, x),
        pick(r_new, r),
        pick(g_new, g),
        pick(H_new, H),
        pick(Hd_new, Hd),
        pick(cost_new, cost),
        lam_new,
        nu_new,
        it + 1,
        done,
    )


@jax.jit
def _lm(theta0, data, prior, delta, max_steps, rtol, atol):
    """Levenberg-Marquardt (Nielsen's damping update) on the analytic normal equations,
    with Cholesky solves of ``(J^T J + lambda diag(J^T J)) step = -J^T r``.

    Every trial point is evaluated with its normal equations (one traced evaluation in
    the loop body keeps the compile short; a rejected step wastes one Jacobian).  The
    first iteration evaluates ``theta0`` itself (a zero step).  Returns
    ``(theta, steps, converged, data_residuals, H_data)``; the residuals are robust ones
    when ``delta > 0`` (see :func:`_unrobust`).
    """
    x0, unravel = ravel_pytree(theta0)

    def ne(x):
        return _normal_equations(unravel(x), data, prior, delta)

    def cond(s):
        return (s[8] < max_steps) & (~s[9])

    s = jax.lax.while_loop(
        cond, lambda s: _lm_iter(s, ne, rtol, atol), _lm_state0(x0, data["obs"].size)
    )
    return unravel(s[0]), s[8] - 1, s[9], s[1], s[4]


@eqx.filter_jit
def _lm_many(theta0, data, prior, delta, max_steps, rtol, atol, lanes: int = 8):
    """Many independent fits of one shape (leading axis ``N`` on every leaf of
    ``theta0``, ``data`` and ``prior``) by :func:`_lm` on ``lanes`` vmapped lanes that
    are refilled from the queue as soon as their fit ends.

    A ``vmap`` of a whole fit runs until its slowest member converges (see
    ``shared/anchors/fit_bench.out``), while a sequential ``lax.map`` pays XLA's
    per-operation cost once per fit.  Here every iteration advances all lanes by one LM
    step; a lane whose fit has converged (or hit ``max_steps``) writes its result and
    loads the next problem, so lanes idle only at the very end of the queue.  Returns
    ``(theta (N, ...), steps (N,), converged (N,), cost (N,))``.  On one CPU core a
    ``lax.map`` of :func:`_lm` is still ~10 % faster on the benchmark's torso-only trials
    (median 5 steps, max 7 since the start follows the data); lanes pay where step
    counts spread widely or on an accelerator.
    """
    x0s = jax.vmap(lambda th: ravel_pytree(th)[0])(theta0)
    _, unravel = ravel_pytree(jax.tree.map(lambda a: a[0], theta0))
    n, p = x0s.shape
    n_d = data["obs"][0].size
    lanes = min(int(lanes), n)

    def take(tree, idx):
        return jax.tree.map(lambda a: a[idx], tree)

    def where(mask, a, b):
        return jax.tree.map(
            lambda u, v: jnp.where(mask.reshape(mask.shape + (1,) * (u.ndim - 1)), u, v), a, b
        )

    idx0 = jnp.arange(lanes)
    S = jax.vmap(lambda x: _lm_state0(x, n_d))(x0s[idx0])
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

    def step_one(s, d, pr):
        return _lm_iter(s, lambda x: _normal_equations(unravel(x), d, pr, delta), rtol, atol)

    def body(c):
        S, idx, d, pr, active, nxt, out_x, out_it, out_ok, out_cost = c
        S = jax.vmap(step_one)(S, d, pr)
        it, conv = S[8], S[9]
        fin = active & (conv | (it >= max_steps))
        w = jnp.where(fin, idx, n)  # out of range: dropped
        out_x = out_x.at[w].set(S[0], mode="drop")
        out_it = out_it.at[w].set((it - 1).astype(jnp.int32), mode="drop")
        out_ok = out_ok.at[w].set(conv, mode="drop")
        out_cost = out_cost.at[w].set(S[5], mode="drop")
        new = nxt + jnp.cumsum(fin) - 1
        load = fin & (new < n)
        gi = jnp.clip(new, 0, n - 1)
        S = where(load, jax.vmap(lambda x: _lm_state0(x, n_d))(x0s[gi]), S)
        d = where(load, take(data, gi), d)
        pr = where(load, take(prior, gi), pr)
        idx = jnp.where(load, new, idx)
        active = (active & ~fin) | load
        return S, idx, d, pr, active, nxt + jnp.sum(fin), out_x, out_it, out_ok, out_cost

    c = jax.lax.while_loop(lambda c: jnp.any(c[4]), body, carry)
    return jax.vmap(unravel)(c[6]), c[7], c[8], c[9]


@eqx.filter_jit
def _solve_optx(theta0, data, prior, delta, max_steps, rtol, atol):
    """The same problem through optimistix's Levenberg-Marquardt (for cross-checks and
    the benchmark's solver comparison)."""
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol, linear_solver=lx.QR())
    sol = optx.least_squares(
        _residuals,
        solver,
        theta0,
        args=(data, prior, delta),
        max_steps=max_steps,
        throw=False,
    )
    th = sol.value
    r, _, _, _, Hd = _normal_equations(th, data, prior, jnp.asarray(0.0))
    return th, sol.stats["num_steps"], sol.result == optx.RESULTS.successful, r, Hd


_SOLVERS = {"lm": _lm, "optimistix": _solve_optx}


def _solve(theta0, data, prior, delta, max_steps, rtol, atol, solver="lm"):
    if solver == "optimistix":  # optimistix needs a static step cap
        return _solve_optx(theta0, data, prior, delta, int(max_steps), float(rtol), float(atol))
    # numbers go in as arrays: Python scalars would be static and recompile per value
    return _SOLVERS[solver](
        theta0,
        data,
        prior,
        delta,
        np.asarray(max_steps),
        np.asarray(rtol, dtype=float),
        np.asarray(atol, dtype=float),
    )


@eqx.filter_jit
def _jacobian(theta, data):
    flat, unravel = ravel_pytree(theta)

    def f(x):
        return _data_residuals(unravel(x), data)

    return jax.jacfwd(f)(flat), flat


# ---------------------------------------------------------------------------------------
def _fill_nan_linear(y: np.ndarray) -> np.ndarray:
    out = y.copy()
    for c in range(y.shape[1]):
        v = y[:, c]
        ok = np.isfinite(v)
        if ok.sum() == 0:
            out[:, c] = 0.0
        elif ok.sum() < len(v):
            idx = np.arange(len(v))
            out[:, c] = np.interp(idx, idx[ok], v[ok])
    return out


def _mid(p, a, b):
    return 0.5 * (p[:, _J[a]] + p[:, _J[b]])


def _robust_mean_over_joints(p, names):
    cols = [p[:, _J[n]] for n in names]
    return np.nanmean(np.stack(cols, 0), axis=0)


def _check_input(traj: Trajectory, joints):
    pos = np.asarray(traj.positions, float)
    if pos.shape[0] == 0:
        raise GaitfitError("the trajectory has no frames")
    if np.any(np.isinf(pos)):
        raise GaitfitError("the trajectory contains infinite values; use NaN for missing")
    valid = np.all(np.isfinite(pos), -1)
    if joints is not None:
        unknown = [j for j in joints if j not in JOINTS]
        if unknown:
            raise GaitfitError(
                f"unknown joint(s) {', '.join(unknown)}; choose from {', '.join(JOINTS)}"
            )
        keep = np.array([j in joints for j in JOINTS])
        valid = valid & keep[None, :]
    if not valid.any():
        raise GaitfitError("every value is missing: nothing to fit")
    n_joints_seen = int(valid.any(0).sum())
    if n_joints_seen < 2:
        raise GaitfitError(
            f"only {n_joints_seen} joint is ever seen; the walker needs at least two joints "
            "(e.g. both ankles) to be fitted"
        )
    return pos, valid


def _init_period_phase(pos, valid, times, fps, period_s, fwd_axis_fn):
    """Period by autocorrelation (or given) and phase from the ankle separation."""
    p = np.where(valid[..., None], pos, np.nan)
    if period_s is None:
        try:
            period_s = estimate_period(p if p.shape[2] == 3 else _pad3(p), fps)
        except GaitfitError:
            # fall back on any moving joint pair
            raise
    dur = float(times[-1] - times[0]) + 1.0 / fps
    if dur < 0.9 * period_s:
        raise GaitfitError(
            f"the recording ({dur:.2f} s) is shorter than one gait cycle ({period_s:.2f} s); "
            "record at least one full cycle"
        )
    sep = fwd_axis_fn(p[:, _J["r_ankle"]] - p[:, _J["l_ankle"]])
    ok = np.isfinite(sep)
    phase = 0.0
    if ok.sum() > 4:
        w = _TWO_PI / period_s
        A = np.stack([np.cos(w * times[ok]), np.sin(w * times[ok]), np.ones(ok.sum())], -1)
        c, *_ = np.linalg.lstsq(A, sep[ok], rcond=None)
        # sep ~ R cos(w t - d): max (right foot forward, phase 0) at t* = d / w
        d = math.atan2(c[1], c[0])
        phase = (-(d / w) / period_s) % 1.0
    elif p.shape[2] == 3:
        phase = _phase_from_twist(p, times, period_s, fwd_axis_fn)
    return float(period_s), float(phase)


def _phase_from_twist(p, times, period_s, fwd_of) -> float:
    """Gait phase from the torso's twist (3D, no ankles seen; 0 when unresolved).

    The yaw of the shoulder line minus that of the hip line is ``-(a_s + a_h) cos(2 pi
    phi)`` (Table 2's counter-rotation, signs of :func:`gaitfit.model.rotation_angles`),
    and a line's yaw is the forward component of its unit right-minus-left vector.  With
    both amplitudes positive the phase follows; a walker whose shoulders and hips turn
    together (``a_s + a_h`` near 0, or negative) only changes the start, as the fit
    resolves the rest (torso-only data cannot tell ``phi`` from ``phi + 1/2`` with the
    roll and yaw amplitudes negated anyway).
    """

    def unit_fwd(a, b):
        v = p[:, _J[a]] - p[:, _J[b]]
        return fwd_of(v / np.linalg.norm(v, axis=-1, keepdims=True))

    with np.errstate(all="ignore"):
        tw = unit_fwd("r_shoulder", "l_shoulder") - unit_fwd("r_hip", "l_hip")
    ok = np.isfinite(tw)
    if ok.sum() < 8:
        return 0.0
    w = _TWO_PI / period_s
    A = np.stack([np.cos(w * times[ok]), np.sin(w * times[ok]), np.ones(ok.sum())], -1)
    c, *_ = np.linalg.lstsq(A, tw[ok], rcond=None)
    sd = float(np.std(tw[ok] - A @ c))
    amp = math.hypot(c[0], c[1])
    if amp < max(math.radians(1.0), 3.0 * sd * math.sqrt(2.0 / ok.sum())):
        return 0.0  # no measurable twist: keep the default start
    d = math.atan2(c[1], c[0])  # tw ~ amp cos(w t - d) = amp cos(w t + 2 pi phase + pi)
    return (-(d / w) / period_s - 0.5) % 1.0


def _pad3(p2):
    return np.concatenate([p2, np.zeros(p2.shape[:2] + (1,))], -1)


def _base_theta(period, phase, L0, s0, h0, seg0, n_harm):
    limb = np.asarray(table3_limb_coeffs(n_harm))
    return {
        "log_s": np.log(s0),
        "log_h": np.log(h0),
        "rot_s": np.array([1.0, 4.0, 2.0]),
        "rot_h": np.array([1.0, 4.0, 4.0]),
        "log_T": np.log(period),
        "phase": phase,
        "limb": limb,
        "log_seg": np.log(seg0),
        "head": np.array([0.6, 0.06]),
        "log_L": np.log(L0),
        "osc": np.zeros((3, 4)),
        "tilt": np.zeros(2),
    }


def _to_jnp(tree):
    def conv(x):
        x = np.asarray(x)
        return x if x.dtype.kind in "iu" else x.astype(float)

    # one device_put of the whole tree: compiles nothing (jnp.asarray compiles a kernel
    # per shape) and dispatches once (per leaf it cost ~0.1 ms each, 26 leaves a fit)
    return jax.device_put(jax.tree.map(conv, tree))


def _measured_proportions(p, L0):
    def med_dist(a, b):
        d = np.linalg.norm(p[:, _J[a]] - p[:, _J[b]], axis=-1)
        d = d[np.isfinite(d)]
        return float(np.median(d)) / L0 if d.size else np.nan

    seg = []
    for pairs, default in (
        ((("r_hip", "r_knee"), ("l_hip", "l_knee")), 0.77),
        ((("r_knee", "r_ankle"), ("l_knee", "l_ankle")), 0.77),
        ((("r_shoulder", "r_elbow"), ("l_shoulder", "l_elbow")), 0.59),
        ((("r_elbow", "r_wrist"), ("l_elbow", "l_wrist")), 0.56),
    ):
        vals = [med_dist(*pr) for pr in pairs]
        vals = [v for v in vals if np.isfinite(v) and v > 0.05]
        seg.append(float(np.mean(vals)) if vals else default)
    s = med_dist("r_shoulder", "l_shoulder")
    h = med_dist("r_hip", "l_hip")
    return np.array(seg), s, h


def _prepare_common(traj, joints, period_s, n_frames_cap=_MAX_FRAMES):
    pos, valid = _check_input(traj, joints)
    times = np.asarray(traj.times, float)
    fps = float(traj.fps)
    notes = []
    if pos.shape[0] > n_frames_cap:
        # thin high frame rates (keeping >= 20 frames per second), then keep a central
        # contiguous window: striding alone would alias the gait of a long recording
        stride = max(1, min(int(math.ceil(pos.shape[0] / n_frames_cap)), int(fps // 20)))
        pos, valid, times = pos[::stride], valid[::stride], times[::stride]
        fps = fps / stride
        note = f"long recording: fitted every {stride}th frame" if stride > 1 else ""
        if pos.shape[0] > n_frames_cap:
            i0 = (pos.shape[0] - n_frames_cap) // 2
            pos, valid = pos[i0 : i0 + n_frames_cap], valid[i0 : i0 + n_frames_cap]
            times = times[i0 : i0 + n_frames_cap]
            note = (note + "; " if note else "long recording: ") + (
                f"fitted the central {n_frames_cap} frames ({times[-1] - times[0]:.1f} s)"
            )
        notes.append(note)
    if valid.any(1).sum() < 8:
        raise GaitfitError(
            f"only {int(valid.any(1).sum())} frames have any joint; need at least one gait "
            "cycle of frames"
        )
    return pos, valid, times, fps, notes


def _motion_check(pos, valid, L0):
    p = np.where(valid[..., None], pos, np.nan)[:, valid.any(0)]  # joints ever seen
    # relative joint motion (whole-body translation removed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no joint
        centre = np.nanmean(p, axis=1, keepdims=True)
        sd = np.nanstd(p - centre, axis=0)
    if not np.any(np.isfinite(sd)) or np.nanmax(sd) < 0.01 * L0:
        raise GaitfitError(
            "the joints do not move relative to each other: the walker is standing still, "
            "so there is no gait to fit"
        )


def _movavg(x, w):
    """Centred moving average over ``w`` frames, NaN-aware (NaN where mostly missing)."""
    ok = np.isfinite(x)
    k = np.ones(max(1, int(w)))
    num = np.convolve(np.where(ok, x, 0.0), k, "same")
    den = np.convolve(ok.astype(float), k, "same")
    return np.where(den > 0.3 * k.size, num / np.maximum(den, 1e-300), np.nan)


def _steady_window(traj, period_s, up, max_turn_deg=45.0):
    """Longest run of steady walking in a 3D recording, as ``(start, stop, period)``
    (frames, and the period estimate of the whole recording), or ``None`` to fit every
    frame.

    Real recordings hold standing, gait initiation, sharp turns (KinectGait walkers
    reverse on their semicircle) and non-gait moves (CMU 131_01): the periodic model fits
    none of them.  A frame walks when the ankles' horizontal speed relative to the pelvis,
    averaged over one cycle, exceeds half its 90th percentile (and 0.3 leg lengths/s); it
    is steady when the lateral (right-left) line turns less than ``max_turn_deg`` per
    cycle.  Steady data (every synthetic walker) keep all frames.
    """
    p = np.asarray(traj.positions, float)
    T, fps = p.shape[0], float(traj.fps)
    need = ("r_hip", "l_hip", "r_ankle", "l_ankle")
    if T < 16 or any(not np.all(np.isfinite(p[:, _J[n]]), -1).any() for n in need):
        return None
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            u = up_vector(p, up)
            P0 = float(period_s) if period_s is not None else estimate_period(p, fps)
        except GaitfitError:
            if period_s is None:
                P0 = 1.1  # typical adult gait cycle: only sets the smoothing length
            else:
                return None
        w = max(3, int(round(P0 * fps)))
        if T < 2 * w:  # too short to hold both walking and anything else
            return None
        pel = 0.5 * (p[:, _J["r_hip"]] + p[:, _J["l_hip"]])
        leg = np.nanmedian(np.linalg.norm(p[:, _J["r_hip"]] - p[:, _J["r_ankle"]], axis=-1))
        if not np.isfinite(leg) or leg <= 0:
            return None
        speed = []
        for a in ("r_ankle", "l_ankle"):
            rel = p[:, _J[a]] - pel
            rel = rel - (rel @ u)[:, None] * u
            v = np.linalg.norm(np.diff(rel, axis=0), axis=-1) * fps / leg
            speed.append(np.concatenate([v[:1], v]))
        act = _movavg(np.nanmean(np.stack(speed), 0), w)
        if not np.any(np.isfinite(act)):
            return None
        walking = np.isfinite(act) & (act > max(0.5 * np.nanpercentile(act, 90), 0.3))
        lat = []
        for a, b in (("r_shoulder", "l_shoulder"), ("r_hip", "l_hip")):
            v = p[:, _J[a]] - p[:, _J[b]]
            v = v - (v @ u)[:, None] * u
            lat.append(v / np.linalg.norm(v, axis=-1, keepdims=True))
        lat = np.nanmean(np.stack(lat), 0)
        lat = np.stack([_movavg(lat[:, k], w) for k in range(3)], -1)
        h = max(1, w // 2)
        if T > h:
            a, b = lat[h:], lat[:-h]
            cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
            rate = np.full(T, np.nan)
            rate[h // 2 : h // 2 + T - h] = np.degrees(np.arccos(np.clip(cos, -1, 1))) * w / h
            walking &= ~(rate > max_turn_deg)
    best, i = (0, 0), 0
    while i < T:
        if walking[i]:
            j = i
            while j < T and walking[j]:
                j += 1
            if j - i > best[1] - best[0]:
                best = (i, j)
            i = j
        else:
            i += 1
    n = best[1] - best[0]
    if n < 1.5 * P0 * fps or T - n < max(0.05 * T, 0.25 * P0 * fps):
        return None
    return best[0], best[1], P0


def _body_size(p) -> float:
    """Torso length in data units: median shoulder-hip midpoint distance, else from the
    legs (hip to ankle ~ 1.5 torso), else a quarter of the data's span."""
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    tl = np.linalg.norm(ms - mh, axis=-1)
    tl = tl[np.isfinite(tl)]
    if tl.size:
        L0 = float(np.median(tl))
    else:
        d = np.concatenate(
            [np.linalg.norm(p[:, _J[f"{s}_hip"]] - p[:, _J[f"{s}_ankle"]], axis=-1) for s in "rl"]
        )
        d = d[np.isfinite(d)]
        if d.size:
            L0 = float(np.median(d)) / 1.5
        else:
            span = np.nanmax(np.nanmax(p, axis=(0, 1)) - np.nanmin(p, axis=(0, 1)))
            L0 = float(span) / 4.0
    if not np.isfinite(L0) or L0 <= 0:
        raise GaitfitError("cannot find the body's size from the data")
    return L0


def _data_arrays(pos, valid, times, B, L0) -> dict:
    """The fit's data arrays: observations (NaN -> 0 with weight 0), weights, times from
    0, the spline basis and the length unit."""
    return {
        "obs": np.where(valid[..., None], pos, 0.0),
        "w": valid.astype(float),
        "t": times - times[0],
        "B": B,
        "unit": L0,
    }


def _turn_per_cycle(times, ang, ok, period) -> float:
    """Mean heading change per gait cycle (degrees, absolute) from the per-frame heading
    ``ang`` (radians, unwrapped): the slope of a straight line through it."""
    if ok.sum() < 4 or np.ptp(times[ok]) <= 0:
        return 0.0
    return abs(math.degrees(float(np.polyfit(times[ok], ang[ok], 1)[0]) * period))


#: mean heading change (deg per cycle) above which the path and heading splines get knots
#: every cycle (at most twice ``max_knot_intervals``): a walker turning 120 deg in 4
#: cycles left an 8 mm RMS misfit (5 mm noise) with knots every 2 cycles, none with 1.
#: The real files turn 0-8.5 deg per cycle and keep the default spacing.
_TURNING_DEG_PER_CYCLE = 10.0


def _knot_intervals(dur, period, turn_deg, opts) -> int:
    """Number of B-spline intervals of the path and heading (3D)."""
    kc, cap = opts.knot_cycles, opts.max_knot_intervals
    if turn_deg > _TURNING_DEG_PER_CYCLE:
        kc, cap = min(kc, 1.0), 2 * cap
    return max(1, min(cap, int(math.ceil(dur / (kc * period)))))


def _init_tilt(p, R_align, min_deg=10.0) -> np.ndarray:
    """Start of the tilt ``(ax, az)`` (:func:`_tilt`): the body's measured ankle->head
    axis where it lies more than ``min_deg`` off the up of ``R_align`` (a coordinate
    axis, :func:`gaitfit.indices.up_vector`), as in data recorded in a rotated frame;
    zero otherwise (the few degrees of a walker's lean are left to the fit, as before).
    ``R_align @ tilt(ax, az) @ e_y = (-sin az cos ax, cos az cos ax, sin ax)`` in body
    axes, solved for the measured direction."""
    try:
        d = body_axis(p)
    except GaitfitError:
        return np.zeros(2)
    b = R_align.T @ (d / np.linalg.norm(d))
    if math.degrees(math.acos(np.clip(b[1], -1.0, 1.0))) <= min_deg:
        return np.zeros(2)
    return np.array([math.asin(np.clip(b[2], -1.0, 1.0)), math.atan2(-b[0], b[1])])


def _setup_3d(traj, joints, period_s, up, opts):
    pos, valid, times, fps, notes = _prepare_common(traj, joints, period_s)
    p = np.where(valid[..., None], pos, np.nan)
    # the vertical from every joint in the file, even when fitting a subset (ankles only)
    full = np.asarray(traj.positions, float)
    body = full if full.shape[0] == p.shape[0] else p
    u = up_vector(body, up)
    # torso length and lateral direction
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    L0 = _body_size(p)
    _motion_check(pos, valid, L0)
    lat_parts = []
    for a, b in (
        ("r_shoulder", "l_shoulder"),
        ("r_hip", "l_hip"),
        ("r_knee", "l_knee"),
        ("r_ankle", "l_ankle"),
        ("r_elbow", "l_elbow"),
    ):
        v = p[:, _J[a]] - p[:, _J[b]]
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        lat_parts.append(v / n)
    lat_t = np.nanmean(np.stack(lat_parts, 0), axis=0)  # (T, 3)
    lat = np.nanmean(lat_t, axis=0)
    if not np.all(np.isfinite(lat)):
        # no left/right pair: heading from the direction of travel
        c = np.nanmean(p, axis=1)
        v = np.nanmean(np.diff(c, axis=0), axis=0)
        fwd = v - (v @ u) * u
        if np.linalg.norm(fwd) < 1e-9:
            raise GaitfitError("cannot find the walking direction (no left/right joint pair)")
        fwd /= np.linalg.norm(fwd)
        lat = np.cross(fwd, u)
        lat_t = np.tile(lat, (len(p), 1))
    r0 = lat - (lat @ u) * u
    r0 = r0 / np.linalg.norm(r0)
    f0 = np.cross(u, r0)
    R_align = np.stack([f0, u, r0], -1)  # columns: body x, y, z in data axes
    tilt0 = _init_tilt(body, R_align)
    M0 = R_align @ tilt_np(*tilt0)  # the tilted body axes at the start

    def fwd_of(v):
        return v @ M0[:, 0]

    period, phase = _init_period_phase(pos, valid, times, fps, period_s, fwd_of)
    # per-frame heading from the lateral direction: its angle about the (tilted) body up,
    # R_align @ tilt @ R_y(heading) @ e_z = lateral, R_y(a) e_z = (sin a, 0, cos a)
    # (the sign was flipped before 2026-12: the start mirrored a turning walk's heading)
    lat_h = lat_t @ M0  # body axes
    ang = np.arctan2(lat_h[:, 0], lat_h[:, 2])
    okh = np.isfinite(ang)
    ang = np.unwrap(np.where(okh, ang, 0.0))
    dur = float(times[-1] - times[0])
    n_int = _knot_intervals(dur, period, _turn_per_cycle(times, ang, okh, period), opts)
    B = _bspline_basis(times, n_int)
    # smooth heading over one cycle before fitting the spline (the yaw wobble averages out)
    hc, *_ = (
        np.linalg.lstsq(B[okh], ang[okh], rcond=None)
        if okh.sum() > B.shape[1]
        else (np.zeros(B.shape[1]),)
    )
    # Cm path
    seg0, s0, h0 = _measured_proportions(p, L0)
    s0 = s0 if np.isfinite(s0) and s0 > 0.05 else 0.8
    h0 = h0 if np.isfinite(h0) and h0 > 0.05 else 0.8
    c0 = s0 / (s0 + h0)
    cm_est = ms + c0 * (mh - ms)
    if not np.any(np.all(np.isfinite(cm_est), -1)):
        cm_est = np.nanmean(p, axis=1)
    cm_f = _fill_nan_linear(cm_est)
    pc, *_ = np.linalg.lstsq(B, cm_f, rcond=None)
    theta = _base_theta(period, phase, L0, s0, h0, seg0, opts.n_harmonics)
    theta["path"] = pc
    theta["heading"] = hc
    theta["tilt"] = tilt0
    data = {**_data_arrays(pos, valid, times, B, L0), "R_align": R_align}
    # phase relative to the shifted time origin
    theta["phase"] = (phase + times[0] / period) % 1.0
    return theta, data, notes, {"up": u, "L0": L0, "times": times}


def _setup_2d(traj, joints, period_s, opts, azimuth_hint=None):
    pos, valid, times, fps, notes = _prepare_common(traj, joints, period_s)
    if traj.coords != "image":
        # a 2D world trajectory (y up): convert to image orientation (y down)
        pos = pos * np.array([1.0, -1.0])
    p = np.where(valid[..., None], pos, np.nan)
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    L0 = _body_size(p)
    _motion_check(pos, valid, L0)
    c = np.nanmean(p, axis=1)
    vel = np.nanmean(np.diff(c, axis=0), axis=0) * fps
    moving_x = np.sign(vel[0]) if abs(vel[0]) > 0.05 * L0 else 0.0

    if moving_x != 0:
        fwd_sign = moving_x
    elif azimuth_hint is not None and abs(math.cos(math.radians(azimuth_hint))) > 0.3:
        fwd_sign = math.copysign(1.0, math.cos(math.radians(azimuth_hint)))
    else:
        fwd_sign = 0.0

    def fwd_of(v):
        return v[..., 0] * (fwd_sign if fwd_sign != 0 else 1.0)

    period, phase = _init_period_phase(pos, valid, times, fps, period_s, fwd_of)
    dur = float(times[-1] - times[0])
    n_int = max(1, min(opts.max_knot_intervals, int(math.ceil(dur / (opts.knot_cycles * period)))))
    B = _bspline_basis(times, n_int)
    seg0 = np.array([0.77, 0.77, 0.59, 0.56])
    theta = _base_theta(period, phase, L0, 0.8, 0.8, seg0, opts.n_harmonics)
    cm_est = ms + 0.5 * (mh - ms)
    if not np.any(np.all(np.isfinite(cm_est), -1)):
        cm_est = np.nanmean(p, axis=1)
    pc, *_ = np.linalg.lstsq(B, _fill_nan_linear(cm_est), rcond=None)
    theta["path"] = pc
    theta["az"] = np.array(45.0)
    theta["el"] = np.array(0.0)
    del theta["tilt"]
    data = _data_arrays(pos, valid, times, B, L0)
    theta["phase"] = (phase + times[0] / period) % 1.0
    return theta, data, notes, {"moving_x": moving_x, "fwd_sign": fwd_sign, "L0": L0}


def _observed_joints(w) -> _Joints:
    """The joints with data in any frame (static): the normal equations compute only
    their kinematics, and only the parameters that move them enter the GEMMs."""
    return _Joints(tuple(int(j) for j in np.flatnonzero(np.asarray(w).sum(0) > 0)))


def _pad_data(data, theta):
    """Pad frames to a bucket size (zero weight) and the spline basis to a multiple of 4,
    so that recordings of similar length share one compiled solver."""
    T = data["obs"].shape[0]
    Tb = _bucket(T)
    K = data["B"].shape[1]
    Kb = int(math.ceil(K / 8) * 8)
    out = dict(data)
    out["jsel"] = _observed_joints(data["w"])
    if Tb > T:
        pad = Tb - T
        out["obs"] = np.concatenate([data["obs"], np.zeros((pad,) + data["obs"].shape[1:])])
        out["w"] = np.concatenate([data["w"], np.zeros((pad,) + data["w"].shape[1:])])
        out["t"] = np.concatenate([data["t"], np.full(pad, data["t"][-1])])
        out["B"] = np.concatenate([data["B"], np.repeat(data["B"][-1:], pad, 0)])
    if Kb > K:
        out["B"] = np.concatenate([out["B"], np.zeros((out["B"].shape[0], Kb - K))], 1)
        th = dict(theta)
        for key in ("path", "heading"):
            if key in th:
                v = np.asarray(th[key])
                padv = np.zeros((Kb - K,) + v.shape[1:])
                th[key] = np.concatenate([v, padv], 0)
        theta = th
    return out, theta, T, K


def _prior(theta, weight, n_data):
    limb_scale = np.ones_like(np.asarray(theta["limb"]))
    limb_scale[..., 3:] = 3.0  # higher harmonics held closer to Table 3
    return {
        "w": np.asarray(weight * math.sqrt(max(n_data, 1) / 1000.0)),
        "limb": np.asarray(theta["limb"], dtype=float),
        "limb_scale": np.asarray(limb_scale, dtype=float),
        "log_seg": np.asarray(theta["log_seg"], dtype=float),
        "head": np.asarray(theta["head"], dtype=float),
        # the measured widths (or the defaults where a pair is never seen): holds the
        # widths where no fitted joint pins them (legs only: s moves the joints only
        # through Cm's height, which the path absorbs; the LM drifted along that valley
        # for 200 steps); the data outweigh it wherever the shoulders and hips are seen
        "log_s": np.asarray(theta["log_s"], dtype=float),
        "log_h": np.asarray(theta["log_h"], dtype=float),
    }


def _run(th, jd, prior, opts, robust: bool):
    """LM fit, then (optionally) a pseudo-Huber refit at 3 x the robust residual SD.

    Returns ``(theta, steps, converged, data_residuals, J)``.
    """
    th, steps, ok, r, J = _solve(
        th, jd, prior, jnp.asarray(0.0), opts.max_steps, opts.rtol, opts.atol, opts.solver
    )
    steps_total = int(steps)
    if robust:
        rr = np.asarray(r)
        wmask = np.repeat(np.asarray(jd["w"]).reshape(-1), jd["obs"].shape[-1]) > 0
        rv = rr[wmask]
        sig = 1.4826 * np.median(np.abs(rv - np.median(rv))) if rv.size else 0.0
        # the robust refit only runs when there are outliers (residuals beyond 6 SD);
        # its scale has a floor of 0.01 torso (~5 mm) so clean data keep the L2 optimum
        sig = max(sig, 0.01 / 3.0)
        if rv.size and np.max(np.abs(rv)) > 6.0 * sig:
            delta = 3.0 * sig
            th, steps, ok, r, J = _solve(
                th,
                jd,
                prior,
                jnp.asarray(delta),
                opts.max_steps,
                opts.rtol,
                opts.atol,
                opts.solver,
            )
            steps_total += int(steps)
            if opts.solver == "lm":
                r = _unrobust(np.asarray(r), delta)
    return th, steps_total, bool(ok), np.asarray(r), np.asarray(J)


def _unrobust(rr: np.ndarray, delta: float) -> np.ndarray:
    """Invert the pseudo-Huber residual transform: plain residuals from robust ones."""
    q = 1.0 + rr**2 / (2.0 * delta**2)
    return np.sign(rr) * delta * np.sqrt(np.maximum(q**2 - 1.0, 0.0))


def _unreliable_hips(obs, valid, L0):
    """A warning when the hip points cannot carry hip indices, else ``None``.

    Hip joint centres are rigid points about 0.35-0.4 torso lengths apart (CMU 02_01:
    194 mm for a 511 mm torso).  Points much closer (< 0.3 torso) whose separation also
    changes by more than 10 % (SD) from frame to frame are not joint centres (the Kinect
    v1 skeleton's hips are 7-13 cm apart and jitter by 2-3 cm): hip rotations, Cm, the
    shoulder/hip ratio and the torsion ratio would rest on noise and are withheld.
    """
    ok = valid[:, _J["r_hip"]] & valid[:, _J["l_hip"]]
    if ok.sum() < 8 or not L0 > 0:
        return None
    d = np.linalg.norm(obs[ok, _J["r_hip"]] - obs[ok, _J["l_hip"]], axis=-1)
    med = float(np.median(d))
    cv = float(np.std(d)) / med if med > 0 else np.inf
    if med / L0 < 0.3 and cv > 0.1:
        return (
            f"hip points only {med / L0:.2f} torso lengths apart with {100 * cv:.0f} % "
            "frame-to-frame variation in their distance: not hip joint centres (e.g. a "
            "Kinect skeleton); hip rotations, Cm, shoulder/hip ratio and torsion ratio "
            "withheld (null)"
        )
    return None


def _hip_pitch_unidentified(value, stderr, var, h_ii, rho, sigma):
    """A warning when the fitted constant hip pitch (``rot_h[2]``) is not identified, else
    ``None``.  ``var``: its variance; ``h_ii``: its diagonal of the data-only ``J^T J``.

    To first order a constant pitch of the hip structure about Cm moves the joints as a
    body tilt (``tilt`` turns the hip points about Cm; the path absorbs the shift) plus a
    constant flexion of both thighs (fitted femur offsets) does: what tells them apart
    are second-order terms, products of the pitch with the roll, yaw and limb angles (a
    pitched hip structure rolls and yaws about tilted axes).  The variance inflation
    ``vif = var * h_ii / (s^2 * inflation)`` (variance over the variance with every other
    parameter held fixed) measures that: 4000-13000 in every 3D fit, synthetic or real,
    against about 100 in 2D, where the image vertical fixes the tilt.  On data that follow
    the model (white residuals) those terms suffice (the hip pitch of rotated synthetic
    walkers is recovered with calibrated stderrs).  Where the residuals are strongly
    correlated in time (the model does not follow the walker) they are driven by the
    misfit instead: on CMU 35_01 the pelvis's obliquity runs about 45 deg off the model's
    roll phase (as much in step with the yaw as with the roll), which the model cannot
    follow, and the hip pitch went from -26.5 +- 8.4 to -0.7 +- 11.2 deg when the first
    10 % of the frames were cut.
    """
    s2 = sigma**2 * (1 + rho) / (1 - rho)
    vif = var * h_ii / s2 if s2 > 0 else 0.0
    if vif > 1000.0 and rho > 0.5 and sigma > 1e-4:
        return (
            "hip pitch (the constant forward tilt of the hips) not identifiable from these "
            f"data: its effect on the joints is matched by a body tilt with a thigh flexion "
            f"but for second-order terms (variance inflation {vif:.0f}), which the "
            f"time-correlated misfit (lag-1 r = {rho:.2f}) overwhelms; reported as null"
        )
    if not np.isfinite(stderr) or stderr > max(2.0, abs(value)):
        return f"hip pitch not identifiable from these data (stderr {stderr:.3g} deg); reported as null"
    return None


def _index_entry(value, stderr, *, null=False):
    if null or value is None or not np.isfinite(value):
        return {"value": None, "stderr": None}
    se = None if stderr is None or not np.isfinite(stderr) else float(stderr)
    return {"value": float(value), "stderr": se}


def _uncertainty(th, jd, Hd, r, T_real, dim):
    """Covariance of the flat parameters from the data-only Gauss-Newton matrix."""
    flat = np.concatenate([np.asarray(th[k], float).reshape(-1) for k in sorted(th)])
    Hd = np.asarray(Hd)
    w = np.repeat(np.asarray(jd["w"]).reshape(-1), dim) > 0
    rv = r[w]
    active = np.diag(Hd) > 0
    pa = int(active.sum())
    n = int(w.sum())
    dof = max(n - pa, 1)
    s2 = float(rv @ rv) / dof
    # lag-1 autocorrelation of residual time series -> variance inflation
    R = r.reshape(jd["obs"].shape)[:T_real]
    W = np.asarray(jd["w"])[:T_real]
    num, den = 0.0, 0.0
    for j in range(R.shape[1]):
        for d in range(R.shape[2]):
            ok = (W[1:, j] > 0) & (W[:-1, j] > 0)
            a, b = R[1:, j, d][ok], R[:-1, j, d][ok]
            num += float(a @ b)
            den += float(b @ b)
    rho = float(np.clip(num / den, 0.0, 0.95)) if den > 0 else 0.0
    infl = (1 + rho) / (1 - rho)
    JTJ = Hd[np.ix_(active, active)]
    evals, evecs = np.linalg.eigh(JTJ)
    floor = max(evals.max(), 1e-300) * 1e-14
    inv = (evecs / np.maximum(evals, floor)) @ evecs.T
    cov = np.zeros((Hd.shape[0], Hd.shape[0]))
    idx = np.where(active)[0]
    cov[np.ix_(idx, idx)] = inv * s2 * infl
    return cov, flat, rho, float(np.sqrt(s2)), active


def _derived(th, flat_size: int) -> tuple[dict, np.ndarray]:
    """Derived indices and their gradients w.r.t. the flat parameter vector (delta
    method).  Gradients are analytic: the indices depend on a handful of leaves."""
    offsets, o = {}, 0  # ravel_pytree order: sorted keys, each leaf raveled
    for k in sorted(th):
        n = int(np.size(th[k]))
        offsets[k] = np.arange(o, o + n)
        o += n
    assert o == flat_size
    ls, lh, lT = (float(np.asarray(th[k])) for k in ("log_s", "log_h", "log_T"))
    s, h, T = math.exp(ls), math.exp(lh), math.exp(lT)
    a, b = float(np.asarray(th["rot_s"])[1]), float(np.asarray(th["rot_h"])[1])
    rs, rh = np.asarray(th["rot_s"], float), np.asarray(th["rot_h"], float)
    vals = {
        "cm": s / (s + h),
        "torsion_ratio": abs(a) / max(abs(b), 1e-300),
        "shoulder_hip_ratio": s / h,
        "period_s": T,
        "rot_s": np.concatenate([np.abs(rs[:2]), rs[2:]]),
        "rot_h": np.concatenate([np.abs(rh[:2]), rh[2:]]),
    }
    G = np.zeros((10, flat_size))
    i_s, i_h, i_T = offsets["log_s"][0], offsets["log_h"][0], offsets["log_T"][0]
    G[0, i_s] = s * h / (s + h) ** 2
    G[0, i_h] = -s * h / (s + h) ** 2
    G[1, offsets["rot_s"][1]] = np.sign(a) / max(abs(b), 1e-300)
    G[1, offsets["rot_h"][1]] = -abs(a) * np.sign(b) / max(b * b, 1e-300)
    G[2, i_s] = s / h
    G[2, i_h] = -s / h
    G[3, i_T] = T
    for k in range(3):
        G[4 + k, offsets["rot_s"][k]] = np.sign(rs[k]) if k < 2 else 1.0
        G[7 + k, offsets["rot_h"][k]] = np.sign(rh[k]) if k < 2 else 1.0
    return vals, G


@eqx.filter_jit
def _side_cycle(wp):
    """The walker's joints over one cycle (120 phases), body axes: one compiled call
    (op-by-op evaluation compiled ~100 small kernels on every cold start)."""
    phis = jnp.linspace(0.0, 1.0, 120, endpoint=False)
    return jax.vmap(lambda ph: body_joints(wp, ph))(phis)


def fit(
    traj: Trajectory,
    *,
    joints: tuple[str, ...] | None = None,
    period_s: float | None = None,
    up=None,
    azimuth_hint: float | None = None,
    options: FitOptions | None = None,
) -> FitResult:
    """Fit the walker to a 2D or 3D trajectory (NaN = missing).

    Args:
        traj: the data; 3D in any units/orientation, or 2D image coordinates.
        joints: fit only these joints (e.g. ``("r_ankle", "l_ankle")``).
        period_s: gait period if known (else by autocorrelation).
        up: vertical axis of 3D data (index or vector; default: detected).
        azimuth_hint: 2D data: a viewing azimuth estimate (e.g. the tracker's), which
            replaces the azimuth grid of the multi-start by the hint and its mirror.
        options: :class:`FitOptions`.

    Returns:
        :class:`FitResult` with fitted parameters, covariance and indices with stderr.
    """
    opts = options or FitOptions()
    traj = traj.canonical()
    dim = traj.dim
    window = None
    if dim == 3:
        window = _steady_window(traj, period_s, up)
        n_all = traj.n_frames
        period_init = period_s
        if window is not None:
            window, P_all = window[:2], window[2]
            traj = traj.slice(*window)
            if period_s is None:
                # the window's own estimate, else the whole recording's (the fit refines it)
                try:
                    period_init = estimate_period(np.asarray(traj.positions), float(traj.fps))
                except GaitfitError:
                    period_init = P_all
        theta, data, notes, info = _setup_3d(traj, joints, period_init, up, opts)
        if window is not None:
            notes.insert(
                0,
                f"fitted frames {window[0]}-{window[1] - 1} of {n_all}, the longest stretch "
                "of steady walking (standing, turning or other moves left out)",
            )
        starts = [theta]
    else:
        theta, data, notes, info = _setup_2d(traj, joints, period_s, opts, azimuth_hint)
        data["R_align"] = np.eye(3)
        starts = _starts_2d(theta, info, azimuth_hint)
    data, _, T_real, _ = _pad_data(data, theta)
    starts = [_pad_theta(s, data) for s in starts]
    n_data = int(np.sum(data["w"])) * dim
    prior = _prior(starts[0], opts.prior_weight, n_data)
    jd = _to_jnp(data)

    quick = FitOptions(**{**opts.__dict__, "max_steps": 20})
    runs = []
    for k, th0 in enumerate(starts):
        o = quick if len(starts) > 1 else opts
        th, steps, ok, r, J = _run(_to_jnp(th0), jd, prior, o, robust=len(starts) == 1 and o.robust)
        runs.append((float(r @ r), k, th, steps, ok, r, J))
    runs.sort(key=lambda x: x[0])
    if len(starts) > 1:
        # refine the two best starts fully (the depth-mirror of a 2D view is a strong
        # local minimum that a short run can rank first) and keep the better one
        refined = []
        for _c0, k, th, steps, ok, r, J in runs[:2]:
            th, steps2, ok, r, J = _run(th, jd, prior, opts, opts.robust)
            refined.append((float(r @ r), k, th, steps + steps2, ok, r, J))
        runs = sorted(refined, key=lambda x: x[0])
    _, k_best, th, steps, ok, r, J = runs[0]

    cov, flat, rho, sigma, active = _uncertainty(th, jd, J, r, T_real, dim)
    _, unravel = ravel_pytree(th)
    vals, jac = _derived(th, flat.size)
    jac = np.asarray(jac)
    dcov = jac @ cov @ jac.T
    se_all = np.sqrt(np.clip(np.diag(dcov), 0, None))
    # an index resting on a parameter that no fitted datum depends on (the shoulder yaw
    # when only the legs are fitted) keeps its start value: infinite stderr, not zero
    se_all[np.any((jac != 0) & ~active[None, :], axis=1)] = np.inf
    names = ["cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"]
    se = {n: float(se_all[i]) for i, n in enumerate(names)}
    se_rs = se_all[4:7]
    se_rh = se_all[7:10]

    warn = list(notes)
    obs = np.asarray(data["obs"])[:T_real]
    wv = np.asarray(data["w"])[:T_real] > 0
    pred = obs + r.reshape(np.asarray(data["obs"]).shape)[:T_real] * float(data["unit"])
    pred[~wv] = np.nan
    err = np.linalg.norm(pred - obs, axis=-1)[wv]
    rms = float(np.sqrt(np.mean(err**2))) if err.size else float("nan")
    L = float(np.exp(th["log_L"]))
    if rho > 0.5 and sigma > 1e-4:
        warn.append(
            f"residuals are strongly correlated in time (lag-1 r = {rho:.2f}): the model does "
            "not follow this walker closely; standard errors were inflated accordingly"
        )
    # identifiability: an index whose stderr is as large as the index itself is not
    # supported by the data
    # Cm and s/h both hang on log(s/h); judge them there, where the delta method does not
    # saturate (a run-away width gives Cm -> 1 with a deceptively small stderr)
    g_logit = np.zeros(cov.shape[0])
    g_logit[jac[0] != 0] = 0.0
    i_s = int(np.nonzero(jac[2])[0][0]) if np.any(jac[2]) else None
    i_h = int(np.nonzero(jac[2])[0][-1]) if np.any(jac[2]) else None
    if i_s is not None:
        g_logit[i_s], g_logit[i_h] = 1.0, -1.0
    se_logit = float(np.sqrt(max(g_logit @ cov @ g_logit, 0.0)))
    extra_se = {"log_shoulder_hip_ratio": se_logit}
    cm_null = not np.isfinite(se["cm"]) or se["cm"] > 0.05 or se_logit > 0.25
    rs_y, rh_y = float(vals["rot_s"][1]), float(vals["rot_h"][1])
    tr_null = (
        not np.isfinite(se["torsion_ratio"])
        or se["torsion_ratio"] > 0.5 * float(vals["torsion_ratio"])
        or rh_y < 1e-6
    )
    shr_null = (
        not np.isfinite(se["shoulder_hip_ratio"])
        or se["shoulder_hip_ratio"] > 0.25
        or se_logit > 0.25
    )
    hip_msg = _unreliable_hips(obs, wv, float(data["unit"])) if dim == 3 else None
    if hip_msg:
        warn.append(hip_msg)
        cm_null = tr_null = shr_null = True
    if cm_null:
        warn.append(
            f"center of moment not identifiable from these data (stderr {se['cm']:.3g}); "
            "reported as null"
        )
    if tr_null:
        warn.append(
            "torsion ratio not identifiable from these data (shoulder or hip yaw not "
            f"resolved; stderr {se['torsion_ratio']:.3g}); reported as null"
        )
    if shr_null:
        warn.append("shoulder/hip size ratio not identifiable from these data; reported as null")
    if np.asarray(th["rot_s"])[1] < 0 or np.asarray(th["rot_h"])[1] < 0:
        warn.append(
            "fitted yaw has the opposite phase to the thesis's walk cycle for the "
            + ("shoulders" if np.asarray(th["rot_s"])[1] < 0 else "hips")
            + " (amplitudes are reported as magnitudes)"
        )
    if not ok:
        warn.append("the optimiser stopped before converging")

    def rot_entry(v, s, null_axes):
        return {
            ax: _index_entry(v[i], s[i], null=ax in null_axes or not np.isfinite(s[i]))
            for i, ax in enumerate("xyz")
        }

    yaw_s_null = se_rs[1] > max(2.0, abs(rs_y))
    yaw_h_null = se_rh[1] > max(2.0, abs(rh_y))
    for part, s_ in (("shoulder", se_rs), ("hip", se_rh)):
        blind = [a for a, v in zip("xyz", s_, strict=True) if not np.isfinite(v)]
        if blind and not (part == "hip" and hip_msg):
            warn.append(
                f"{part} rotation about {', '.join(blind)} not identifiable (no fitted joint "
                "depends on it); reported as null"
            )
    i_hz = int(np.nonzero(jac[9])[0][0])
    pitch_h_msg = None
    if not hip_msg and np.isfinite(se_rh[2]):
        pitch_h_msg = _hip_pitch_unidentified(
            float(vals["rot_h"][2]),
            float(se_rh[2]),
            cov[i_hz, i_hz],
            float(J[i_hz, i_hz]),
            rho,
            sigma,
        )
        if pitch_h_msg:
            warn.append(pitch_h_msg)
    # the fitted walker keeps the signed amplitudes (a negative yaw is a reversed phase
    # relation); tree_at skips WalkerParams' user-facing ">= 0" check
    keep = {k: v for k, v in th.items() if k not in ("path", "heading", "az", "el", "tilt", "osc")}
    keep = {k: np.asarray(v) for k, v in keep.items()}
    safe = {**keep, "rot_s": np.abs(keep["rot_s"]), "rot_h": np.abs(keep["rot_h"])}
    wp = eqx.tree_at(
        lambda w: (w.shoulder_rotation_deg, w.hip_rotation_deg),
        _walker(safe),
        (jnp.asarray(keep["rot_s"]), jnp.asarray(keep["rot_h"])),
    )
    try:
        # Cutting's index of the fitted walker, seen from the side over one cycle
        side = np.asarray(_side_cycle(wp))
        cutting = float(cutting_torsion_index(side, up=1, forward=[1.0, 0.0, 0.0]))
    except GaitfitError:
        cutting = None
    indices = {
        "cm": _index_entry(vals["cm"], se["cm"], null=cm_null),
        "torsion_ratio": _index_entry(vals["torsion_ratio"], se["torsion_ratio"], null=tr_null),
        "shoulder_hip_ratio": _index_entry(
            vals["shoulder_hip_ratio"], se["shoulder_hip_ratio"], null=shr_null
        ),
        "period_s": _index_entry(vals["period_s"], se["period_s"]),
        "cutting_torsion_deg": _index_entry(cutting, None, null=cm_null and tr_null),
        "shoulder_rotation_deg": rot_entry(vals["rot_s"], se_rs, "y" if yaw_s_null else ""),
        "hip_rotation_deg": rot_entry(
            vals["rot_h"],
            se_rh,
            "xyz" if hip_msg else ("y" if yaw_h_null else "") + ("z" if pitch_h_msg else ""),
        ),
    }
    extra = {"autocorr": rho, "sigma_torso": sigma, "scale": L, "start": k_best, **extra_se}
    if window is not None:
        extra["window"] = window
    if dim == 2:
        extra["azimuth_deg"] = float(th["az"])
        extra["elevation_deg"] = float(th["el"])
    for w_ in warn:
        warnings.warn(w_, GaitfitWarning, stacklevel=2)
    if window is not None and pred.shape[0] == window[1] - window[0]:
        # predicted on the recording's frames (NaN outside the fitted window)
        full = np.full((n_all,) + pred.shape[1:], np.nan)
        full[window[0] : window[1]] = pred
        pred = full
    return FitResult(
        params=eqx.tree_at(lambda w: w.torso_length, wp, jnp.asarray(1.0)),
        indices=indices,
        covariance=cov,
        rms_residual=rms,
        units=traj.units,
        frames=int(T_real),
        iterations=int(steps),
        converged=bool(ok),
        warnings=warn,
        dim=dim,
        extra=extra,
        predicted=pred,
    )


def _pad_theta(theta, data):
    Kb = data["B"].shape[1]
    th = dict(theta)
    for key in ("path", "heading"):
        if key in th:
            v = np.asarray(th[key])
            if v.shape[0] < Kb:
                th[key] = np.concatenate([v, np.zeros((Kb - v.shape[0],) + v.shape[1:])], 0)
    return th


def _starts_2d(theta, info, azimuth_hint=None):
    mx = info["moving_x"]
    if azimuth_hint is not None:
        # the hint and its depth mirror (orthographic views cannot tell them apart
        # without labels that are right about left and right)
        a = float(azimuth_hint)
        azs = [a, -a] if abs(math.sin(math.radians(a))) > 0.05 else [a]
    elif mx > 0:
        azs = [-60.0, -20.0, 20.0, 60.0]
    elif mx < 0:
        azs = [120.0, 160.0, 200.0, 240.0]
    else:
        azs = [-90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0, 225.0]
    # when the direction of travel is known (motion across the image, or a hint) the
    # ankle lead fixes the phase; otherwise the half-cycle (left/right) ambiguity is
    # searched as well
    dphs = (0.0,) if info.get("fwd_sign", mx) != 0 else (0.0, 0.5)
    out = []
    for az in azs:
        for dph in dphs:
            th = dict(theta)
            th["az"] = np.array(az)
            th["phase"] = (theta["phase"] + dph) % 1.0
            out.append(th)
    return out
