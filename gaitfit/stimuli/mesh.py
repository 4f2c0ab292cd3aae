"""Skinned meshes of the thesis's actor models (Actor Models 2-5), built in a bind pose.

The bind pose is the motion model at rest in torso units: Cm at the origin, body world
axes (x forward, y up, z right), torso circles level, arms and legs hanging straight, so
every bone's bind rotation is the identity and its bind origin is its proximal joint
(:func:`bind_origins`).  Each vertex follows up to two bones of
:data:`gaitfit.stimuli.rig.BONES` with weights ``w`` and ``1 - w`` ("weighted vertices",
the thesis's glossary: "a point of the patch representing an actor's upper chest could
be assigned to follow the motion of the model's shoulder to a large degree and the
motion of the model's hip to a lesser degree"):

``world = w (R_a (L (v - o_a)) + O_a) + (1 - w) (R_b (L (v - o_b)) + O_b)``

with ``L`` the torso length in world units (:func:`skin`).  A vertex with ``w = 1``
follows its bone rigidly.  Dimensions come from the driving walker (:attr:`Rig.dims`),
so one builder fits any walker.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .rig import BONE_INDEX, BONES, Rig

__all__ = [
    "Mesh",
    "bind_origins",
    "skin",
    "figure_mesh",
    "sack_mesh",
    "teapot_mesh",
    "broom_mesh",
    "teapot_patches",
]

B = BONE_INDEX


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in the bind pose with two bone influences per vertex.

    Attributes:
        vertices: ``(V, 3)`` bind-pose positions, torso units (Cm at the origin).
        bones: ``(V, 2)`` int indices into ``BONES``.
        weights: ``(V,)`` weight of ``bones[:, 0]`` (the second bone gets ``1 - w``).
        faces: ``(F, 3)`` int vertex indices.
        albedo: ``(F,)`` diffuse reflectance in ``[0, 1]``.
    """

    vertices: np.ndarray
    bones: np.ndarray
    weights: np.ndarray
    faces: np.ndarray
    albedo: np.ndarray


def bind_origins(dims: dict) -> np.ndarray:
    """``(B, 3)`` bone origins in the bind pose (torso units)."""
    d = dims
    o = np.zeros((len(BONES), 3))
    o[B["head"]] = (0.0, d["t_s"] + d["head"], 0.0)
    for side, sgn in (("r", 1.0), ("l", -1.0)):
        sh = np.array([0.0, d["t_s"], sgn * d["s"] / 2])
        hp = np.array([0.0, -d["t_h"], sgn * d["h"] / 2])
        o[B[f"{side}_humerus"]] = sh
        o[B[f"{side}_ulna"]] = sh - (0, d["humerus"], 0)
        o[B[f"{side}_femur"]] = hp
        o[B[f"{side}_tibia"]] = hp - (0, d["femur"], 0)
    return o


def skin(mesh: Mesh, rig: Rig, origins: np.ndarray) -> np.ndarray:
    """World vertex positions ``(T, V, 3)`` of ``mesh`` driven by ``rig`` (linear blend)."""
    L = rig.torso
    ba, bb = mesh.bones[:, 0], mesh.bones[:, 1]
    la = L * (mesh.vertices - origins[ba])  # (V, 3) local offsets, world units
    lb = L * (mesh.vertices - origins[bb])
    wa = mesh.weights[None, :, None]
    pa = np.einsum("tvij,vj->tvi", rig.R[:, ba], la) + rig.o[:, ba]
    pb = np.einsum("tvij,vj->tvi", rig.R[:, bb], lb) + rig.o[:, bb]
    return wa * pa + (1.0 - wa) * pb


# --------------------------------------------------------------------------- builders


class _Builder:
    def __init__(self):
        self.v, self.b, self.w, self.f, self.a = [], [], [], [], []

    def n(self):
        return sum(len(x) for x in self.v)

    def add(self, verts, bones, weights, faces, albedo):
        base = self.n()
        self.v.append(np.asarray(verts, float))
        self.b.append(np.asarray(bones, int).reshape(-1, 2))
        self.w.append(np.asarray(weights, float).reshape(-1))
        self.f.append(np.asarray(faces, int).reshape(-1, 3) + base)
        self.a.append(np.full(len(self.f[-1]), float(albedo)))

    def mesh(self) -> Mesh:
        return Mesh(
            vertices=np.concatenate(self.v),
            bones=np.concatenate(self.b),
            weights=np.concatenate(self.w),
            faces=np.concatenate(self.f),
            albedo=np.concatenate(self.a),
        )


def _smooth(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _tube(bld, rings, influence, albedo, n_around=12, power=2.0, caps=True):
    """Horizontal rings ``(y, cx, cz, half_x, half_z)`` joined into a closed tube.

    ``influence(y, theta, point) -> (bone_a, bone_b, w)`` binds each vertex; ``power``
    > 2 makes the cross-section a rounded rectangle (superellipse)."""
    th = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    e = 2.0 / power
    cx_, sz_ = np.sign(c) * np.abs(c) ** e, np.sign(s) * np.abs(s) ** e
    verts, bones, weights = [], [], []
    for y, cx, cz, hx, hz in rings:
        for k in range(n_around):
            p = np.array([cx + hx * cx_[k], y, cz + hz * sz_[k]])
            a, b, w = influence(y, th[k], p)
            verts.append(p)
            bones.append((a, b))
            weights.append(w)
    faces = []
    nr = len(rings)
    for i in range(nr - 1):
        for k in range(n_around):
            k2 = (k + 1) % n_around
            a0, a1 = i * n_around + k, i * n_around + k2
            b0, b1 = a0 + n_around, a1 + n_around
            faces += [(a0, b0, a1), (a1, b0, b1)]
    if caps:
        for i, y_idx in ((0, 0), (nr - 1, nr - 1)):
            y, cx, cz, _, _ = rings[y_idx]
            p = np.array([cx, y, cz])
            a, b, w = influence(y, 0.0, p)
            ci = len(verts)
            verts.append(p)
            bones.append((a, b))
            weights.append(w)
            for k in range(n_around):
                k2 = (k + 1) % n_around
                faces.append((ci, i * n_around + k2, i * n_around + k))
    bld.add(verts, bones, weights, faces, albedo)


def _ellipsoid(bld, centre, radii, bone, albedo, n_lat=7, n_lon=12):
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 2)[1:-1]
    rings = [
        (centre[1] + radii[1] * np.sin(a), centre[0], centre[2],
         radii[0] * np.cos(a), radii[2] * np.cos(a))
        for a in lat
    ]  # fmt: skip
    rings = [(centre[1] - radii[1], centre[0], centre[2], 1e-6, 1e-6)] + rings
    rings += [(centre[1] + radii[1], centre[0], centre[2], 1e-6, 1e-6)]
    _tube(bld, rings, lambda y, t, p: (bone, bone, 1.0), albedo, n_around=n_lon, caps=False)


def _rigid(bone):
    return lambda y, t, p: (bone, bone, 1.0)


def _blend(upper, lower, y_lo, y_hi):
    """``upper`` bone from ``y_hi`` up, ``lower`` from ``y_lo`` down, smooth between."""
    return lambda y, t, p: (upper, lower, float(_smooth((y - y_lo) / max(y_hi - y_lo, 1e-9))))


def _limb(bld, d, side, upper, lower, top_bone, r, albedo, n_around=12):
    """Two tapered tubes along a hanging limb; the top ring is shared with ``top_bone``
    and the middle joint ring with both segments (weighted vertices)."""
    o = bind_origins(d)
    sgn = 1.0 if side == "r" else -1.0
    b_up, b_lo = B[f"{side}_{upper}"], B[f"{side}_{lower}"]
    top = o[b_up]
    mid = o[b_lo]
    end_y = mid[1] - d[lower]
    y0, y1 = top[1], mid[1]
    z = sgn * abs(top[2])
    r0, r1, r2 = r

    def infl(y, t, p):
        if y >= y0 - 1e-9:
            return (b_up, top_bone, 0.5)
        if y > y1 + 0.06:
            return (b_up, b_up, 1.0)
        if y >= y1 - 0.06:
            return (b_up, b_lo, float(_smooth((y - (y1 - 0.06)) / 0.12)))
        return (b_lo, b_lo, 1.0)

    ys = [y0, 0.5 * (y0 + y1), y1 + 0.06, y1, y1 - 0.06, 0.5 * (y1 + end_y), end_y]
    rs = [r0, 0.5 * (r0 + r1), r1 * 1.05, r1, r1 * 0.95, 0.5 * (r1 + r2), r2]
    rings = [(y, 0.0, z, rr, rr) for y, rr in zip(ys, rs, strict=True)]
    _tube(bld, rings, infl, albedo, n_around=n_around)
    return np.array([0.0, end_y, z])


def figure_mesh(d: dict) -> Mesh:
    """Actor Model 2, the male figure: torso, neck, head, arms, hands, legs and feet, the
    torso's vertices weighted between the shoulder and hip torso circles by height."""
    bld = _Builder()
    s, h, ts, th = d["s"], d["h"], d["t_s"], d["t_h"]
    sh, hp = B["shoulder"], B["hip"]
    rings = [
        (-th - 0.14, 0.0, 0.0, 0.13, h / 2 + 0.06),
        (-th, 0.0, 0.0, 0.16, h / 2 + 0.12),
        (-th / 2, 0.0, 0.0, 0.14, h / 2 + 0.08),
        (0.0, 0.0, 0.0, 0.13, 0.5 * (s + h) / 2 + 0.03),
        (ts / 2, 0.01, 0.0, 0.15, s / 2 + 0.03),
        (ts - 0.04, 0.0, 0.0, 0.14, s / 2 + 0.07),
        (ts + 0.06, 0.0, 0.0, 0.10, s / 2 - 0.02),
        (ts + 0.11, 0.0, 0.0, 0.07, 0.10),
    ]
    _tube(bld, rings, _blend(sh, hp, -th * 0.6, ts * 0.8), 0.85, n_around=24, power=2.4)
    head_y = ts + d["head"]
    _tube(bld, [(ts + 0.08, 0.0, 0.0, 0.06, 0.065), (head_y - 0.12, 0.02, 0.0, 0.055, 0.06)],
          _rigid(sh), 0.8, n_around=8)  # fmt: skip
    _ellipsoid(bld, (0.03, head_y, 0.0), (0.15, 0.2, 0.13), B["head"], 0.9)
    for side in ("r", "l"):
        wrist = _limb(bld, d, side, "humerus", "ulna", sh, (0.07, 0.05, 0.035), 0.8)
        _ellipsoid(bld, wrist - (0, 0.07, 0), (0.03, 0.075, 0.045), B[f"{side}_ulna"], 0.85)
        ankle = _limb(bld, d, side, "femur", "tibia", hp, (0.1, 0.065, 0.045), 0.75)
        _ellipsoid(bld, ankle + (0.08, -0.03, 0), (0.13, 0.035, 0.05), B[f"{side}_tibia"], 0.7)
    return bld.mesh()


def sack_mesh(d: dict) -> Mesh:
    """Actor Model 3, the flour sack: a rounded sack bound to the torso circles with Cm as
    its waist; its lower corners follow the thighs (the thesis's "motion corresponding to
    the action of the knees", extending the lower extremities forward and back)."""
    bld = _Builder()
    ts, th = d["t_s"], d["t_h"]
    sh, hp = B["shoulder"], B["hip"]
    half = 0.5 * (d["s"] + d["h"]) / 2
    y_bot, y_top = -th - 0.6, ts + 0.3
    prof = [  # y, half depth, half width
        (y_bot, 0.22, half + 0.12),
        (y_bot + 0.08, 0.3, half + 0.2),
        (-th - 0.3, 0.33, half + 0.2),
        (-th, 0.32, half + 0.16),
        (0.0, 0.27, half + 0.04),
        (ts * 0.6, 0.3, half + 0.13),
        (ts + 0.15, 0.27, half + 0.12),
        (y_top - 0.05, 0.2, half + 0.06),
        (y_top, 0.1, half - 0.05),
    ]
    rings = [(y, 0.0, 0.0, hx, hz) for y, hx, hz in prof]

    def infl(y, t, p):
        if y >= 0.0:  # above the waist: shoulders, blending to 50/50 at Cm
            return (sh, hp, 0.5 + 0.5 * float(_smooth(y / ts)))
        if y >= -th:
            return (sh, hp, 0.5 * (1.0 - float(_smooth(-y / th))))
        side = "r" if p[2] >= 0 else "l"
        lat = min(abs(p[2]) / (half + 0.2), 1.0)
        w_leg = 0.85 * float(_smooth((-th - y) / 0.6)) * lat
        return (hp, B[f"{side}_femur"], 1.0 - w_leg)

    _tube(bld, rings, infl, 0.8, n_around=20, power=4.0)
    return bld.mesh()


def teapot_patches() -> tuple[np.ndarray, np.ndarray]:
    """Newell's teapot: ``(32, 16)`` patch indices and ``(306, 3)`` control points (z up)."""
    data = json.loads(resources.files(__package__).joinpath("data/teapot.json").read_text())
    return np.asarray(data["patches"], int), np.asarray(data["vertices"], float)


def _tessellate(patches, cps, n):
    u = np.linspace(0.0, 1.0, n + 1)
    bern = np.stack([(1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u**2 * (1 - u), u**3], -1)
    verts, faces, part = [], [], []
    for pi, idx in enumerate(patches):
        P = cps[idx].reshape(4, 4, 3)
        grid = np.einsum("ai,bj,ijk->abk", bern, bern, P).reshape(-1, 3)
        base = sum(len(v) for v in verts)
        verts.append(grid)
        for a in range(n):
            for b in range(n):
                q0 = base + a * (n + 1) + b
                q1, q2, q3 = q0 + 1, q0 + n + 1, q0 + n + 2
                faces += [(q0, q2, q1), (q1, q2, q3)]
                part += [pi, pi]
    return np.concatenate(verts), np.array(faces), np.array(part)


def teapot_mesh(d: dict, *, n: int = 6) -> Mesh:
    """Actor Model 4, the tea pot: Newell's 32 Bezier patches tessellated ``n x n``; the
    body rides the torso circles (lower part the hips, upper part and lid the shoulders,
    weighted by height), the spout (raised, "one hand in the air") is rigid to the
    shoulder circle, the handle ("the other rests on the hip") to the hip circle; no limb
    motion.  The spout points to the walker's right."""
    patches, cps = teapot_patches()
    v, faces, part = _tessellate(patches, cps, n)
    ts, th = d["t_s"], d["t_h"]
    k = 0.4 * (ts + th)
    y0 = -th - 0.15 * (ts + th)
    # teapot (x spout, y, z up) -> body world (x forward, y up, z right): (y, z, x)
    vw = np.stack([k * v[:, 1], y0 + k * v[:, 2], k * v[:, 0]], -1)
    sh, hp = B["shoulder"], B["hip"]
    # patches 0-11 rim and body, 12-15 handle, 16-19 spout, 20-27 lid, 28-31 bottom
    w = _smooth((v[:, 2] - 0.6) / (2.4 - 0.6))
    bones = np.tile([sh, hp], (len(v), 1))
    vert_part = np.zeros(len(v), int)
    vert_part[faces.ravel()] = np.repeat(part, 3)
    w = np.where((vert_part >= 16) & (vert_part < 28), 1.0, w)  # spout, lid
    w = np.where((vert_part >= 12) & (vert_part < 16), 0.0, w)  # handle
    w = np.where(vert_part >= 28, 0.0, w)  # bottom
    alb = np.where((part >= 20) & (part < 28), 0.95, 0.88)
    return Mesh(vertices=vw, bones=bones, weights=w, faces=faces, albedo=alb)


def broom_mesh(d: dict) -> Mesh:
    """Actor Model 5, the broom: a stick bound to the torso circles, thin arms on the arm
    bones, and the bristles split in two bundles that bend like knees with the legs
    (upper part hip and thigh, lower part thigh and shin)."""
    bld = _Builder()
    ts, th = d["t_s"], d["t_h"]
    sh, hp = B["shoulder"], B["hip"]
    stick = [(y, 0.0, 0.0, 0.035, 0.035) for y in (-th - 0.1, -th, 0.0, ts, ts + 0.9)]
    _tube(bld, stick, _blend(sh, hp, -th, ts), 0.55, n_around=8)
    _tube(bld, [(-th - 0.02, 0.0, 0.0, 0.09, d["h"] / 2 + 0.06),
                (-th - 0.16, 0.0, 0.0, 0.09, d["h"] / 2 + 0.06)], _rigid(hp), 0.5, n_around=12)  # fmt: skip
    o = bind_origins(d)
    # a flat cross-bar that carries the arms at shoulder height
    bar = [(ts - 0.03, 0.0, 0.0, 0.025, d["s"] / 2), (ts + 0.03, 0.0, 0.0, 0.025, d["s"] / 2)]
    _tube(bld, bar, _rigid(sh), 0.55, n_around=8, power=6.0)
    for side in ("r", "l"):
        fem, tib = B[f"{side}_femur"], B[f"{side}_tibia"]
        z = 0.5 * o[fem][2]
        knee_y = o[tib][1]
        foot_y = knee_y - d["tibia"]

        def infl(y, t, p, fem=fem, tib=tib, knee_y=knee_y):
            if y > knee_y:
                return (hp, fem, 1.0 - float(_smooth((-th - 0.1 - y) / (-th - 0.1 - knee_y))))
            return (fem, tib, 1.0 - float(_smooth((knee_y - y) / 0.3)))

        rings = [(-th - 0.12, 0.0, z, 0.08, 0.12), (knee_y + 0.2, 0.0, z, 0.1, 0.15),
                 (knee_y, 0.0, z, 0.11, 0.17), (knee_y - 0.3, 0.0, z, 0.12, 0.19),
                 (foot_y, 0.02, z * 1.3, 0.13, 0.22)]  # fmt: skip
        _tube(bld, rings, infl, 0.95, n_around=10)
        for seg, r in (("humerus", 0.025), ("ulna", 0.022)):
            b = B[f"{side}_{seg}"]
            top = o[b]
            _tube(bld, [(top[1] - d[seg], 0.0, top[2], r, r), (top[1], 0.0, top[2], r, r)],
                  _rigid(b), 0.55, n_around=6)  # fmt: skip
    return bld.mesh()
