"""Per-frame forward kinematics of the walker with its exact (geometric) Jacobian.

The fitter needs ``d joints / d z`` for every frame, where ``z`` is the vector of
per-frame quantities listed in :mod:`gaitfit.fit` (angles, widths, segment lengths,
scale, pose).  Forward-mode autodiff through the rotation chains is memory-bound on
CPU, so this module writes the Jacobian down: for a joint ``p`` carried by a rotation
``theta`` about the world axis ``omega`` through pivot ``c``, ``dp/dtheta = omega x
(p - c)`` (the geometric Jacobian of robotics).  ``tests/test_fit.py`` checks it against
``jax.jacfwd`` of :func:`gaitfit.model.joints_from_angles`.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .model import _limb_rotation, _mm, _mv, _rx, torso_rotation

__all__ = ["local_joints_and_jacobian", "NZ_LOCAL"]

#: number of per-frame local quantities: 6 torso angles, 16 limb angles, s, h,
#: 4 segment lengths, 2 head offsets.
NZ_LOCAL = 30
_EX = np.array([1.0, 0.0, 0.0])  # numpy constants: nothing compiles at import
_EY = np.array([0.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


def _ry(a):
    c, s = jnp.cos(a), jnp.sin(a)
    return jnp.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def local_joints_and_jacobian(z):
    """Joints relative to Cm (torso units, body axes) and ``d joints / d z[:30]``.

    ``z[0:3]`` shoulder (roll, yaw, pitch), ``z[3:6]`` hip, ``z[6:22]`` limb angles
    (8 segments x (x, z), Table 3 signs), ``z[22]`` s, ``z[23]`` h, ``z[24:28]`` femur,
    tibia, humerus, ulna, ``z[28:30]`` head (up, forward); angles in radians.
    Returns ``(X (13, 3), J (13, 3, 30))``.
    """
    s_w, h_w = z[22], z[23]
    S = s_w + h_w
    t_s, t_h = s_w / S, h_w / S
    head_up, head_fwd = z[28], z[29]
    L_fem, L_tib, L_hum, L_uln = z[24], z[25], z[26], z[27]
    zero = jnp.zeros_like(s_w)

    def torso(ang):
        roll, yaw, pitch = ang[0], ang[1], ang[2]
        R = torso_rotation(roll, yaw, pitch)
        Ry = _ry(yaw)
        w_roll = -_mv(Ry, _EX)
        w_pitch = -_mv(_mm(Ry, _rx(-roll)), _EZ)
        return R, (w_roll, _EY, w_pitch)

    Rs, ws = torso(z[0:3])
    Rh, wh = torso(z[3:6])
    la = z[6:22].reshape(8, 2)

    r_sho = _mv(Rs, jnp.stack([zero, t_s, s_w / 2]))
    l_sho = _mv(Rs, jnp.stack([zero, t_s, -s_w / 2]))
    head = _mv(Rs, jnp.stack([head_fwd, t_s + head_up, zero]))
    r_hip = _mv(Rh, jnp.stack([zero, -t_h, h_w / 2]))
    l_hip = _mv(Rh, jnp.stack([zero, -t_h, -h_w / 2]))

    def chain(Rpar, root, i, L1, L2):
        Rx1 = _rx(la[i, 0])
        Rp = _mm(Rpar, _limb_rotation(la[i, 0], la[i, 1]))
        mid = root - L1 * Rp[:, 1]
        Rx2 = _rx(la[i + 1, 0])
        Rd = _mm(Rp, _limb_rotation(la[i + 1, 0], la[i + 1, 1]))
        end = mid - L2 * Rd[:, 1]
        axes = (
            _mv(Rpar, _EX),  # proximal x, pivot root
            -_mv(_mm(Rpar, Rx1), _EZ),  # proximal z, pivot root
            _mv(Rp, _EX),  # distal x, pivot mid
            -_mv(_mm(Rp, Rx2), _EZ),  # distal z, pivot mid
        )
        return mid, end, axes, -Rp[:, 1], -Rd[:, 1]

    r_elb, r_wri, ax_ra, dLh_r, dLu_r = chain(Rs, r_sho, 0, L_hum, L_uln)
    l_elb, l_wri, ax_la, dLh_l, dLu_l = chain(Rs, l_sho, 2, L_hum, L_uln)
    r_kne, r_ank, ax_rl, dLf_r, dLt_r = chain(Rh, r_hip, 4, L_fem, L_tib)
    l_kne, l_ank, ax_ll, dLf_l, dLt_l = chain(Rh, l_hip, 6, L_fem, L_tib)
    X = jnp.stack(
        [head, r_sho, l_sho, r_elb, l_elb, r_wri, l_wri, r_hip, l_hip, r_kne, l_kne, r_ank, l_ank]
    )
    z3 = jnp.zeros(3)
    cols = []
    sho_mask = jnp.array([1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0], dtype=X.dtype)[:, None]
    hip_mask = 1.0 - sho_mask
    # torso angles: the whole subtree rotates about Cm (the origin)
    for w in ws:
        cols.append(jnp.cross(w, X) * sho_mask)
    for w in wh:
        cols.append(jnp.cross(w, X) * hip_mask)

    def limb_cols(axes, root, mid, end, i_mid, i_end):
        out = []
        for k, w in enumerate(axes):
            pivot = root if k < 2 else mid
            c = jnp.zeros((13, 3))
            if k < 2:
                c = c.at[i_mid].set(jnp.cross(w, mid - pivot))
            c = c.at[i_end].set(jnp.cross(w, end - pivot))
            out.append(c)
        return out

    limb = [
        limb_cols(ax_ra, r_sho, r_elb, r_wri, 3, 5),
        limb_cols(ax_la, l_sho, l_elb, l_wri, 4, 6),
        limb_cols(ax_rl, r_hip, r_kne, r_ank, 9, 11),
        limb_cols(ax_ll, l_hip, l_kne, l_ank, 10, 12),
    ]
    # z order: r_humerus(x,z), r_ulna(x,z), l_humerus, l_ulna, r_femur, r_tibia, l_femur, l_tibia
    for lc in limb:
        cols += [lc[0], lc[1], lc[2], lc[3]]
    # widths
    a = h_w / S**2
    b = s_w / S**2
    d_rs_s = _mv(Rs, jnp.stack([zero, a, 0.5 + zero]))
    d_ls_s = _mv(Rs, jnp.stack([zero, a, -0.5 + zero]))
    d_hd_s = _mv(Rs, jnp.stack([zero, a, zero]))
    d_sh_h = _mv(Rs, jnp.stack([zero, -b, zero]))  # all shoulder points, d/dh
    d_hp_s = _mv(Rh, jnp.stack([zero, a, zero]))  # both hips, d/ds
    d_rh_h = _mv(Rh, jnp.stack([zero, -b, 0.5 + zero]))
    d_lh_h = _mv(Rh, jnp.stack([zero, -b, -0.5 + zero]))
    ds = jnp.stack([d_hd_s, d_rs_s, d_ls_s, d_rs_s, d_ls_s, d_rs_s, d_ls_s] + [d_hp_s] * 6)
    dh = jnp.stack([d_sh_h] * 7 + [d_rh_h, d_lh_h, d_rh_h, d_lh_h, d_rh_h, d_lh_h])
    cols += [ds, dh]

    def seg_col(entries):
        c = jnp.zeros((13, 3))
        for i, v in entries:
            c = c.at[i].set(v)
        return c

    cols.append(seg_col([(9, dLf_r), (11, dLf_r), (10, dLf_l), (12, dLf_l)]))  # femur
    cols.append(seg_col([(11, dLt_r), (12, dLt_l)]))  # tibia
    cols.append(seg_col([(3, dLh_r), (5, dLh_r), (4, dLh_l), (6, dLh_l)]))  # humerus
    cols.append(seg_col([(5, dLu_r), (6, dLu_l)]))  # ulna
    cols.append(seg_col([(0, Rs[:, 1])]))  # head up
    cols.append(seg_col([(0, Rs[:, 0])]))  # head forward
    del z3
    return X, jnp.stack(cols, -1)
