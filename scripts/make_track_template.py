"""Regenerate the tracker's labelling templates, ``gaitfit/video/data/template.npz``.

Two walkers, each as Fourier coefficients of its 13 joints relative to Cm over one gait
cycle (torso units, body world axes x forward, y up, z right): harmonics 0..8, rows
``a0, a1..a8`` (cos) and ``b1..b8`` (sin), each ``(13, 3)``; rounded to 6 decimals.

- ``coef``: the default (Table 3) walker, ``WalkerParams()`` (the thesis's model).
- ``real``: the mean gait cycle of the real CMU walks (:data:`WALKS`, in
  ``shared/data/external/cmu-mocap``; 131_01, a stylised start-walk-stop, left out):
  each walk turned into the body frame and measured in torsos
  (:func:`gaitfit.video.render.placement`), put relative to its own Cm point (the
  thesis walker's place between the hip and shoulder midpoints), its per-frame gait
  phase read off the ankles (:func:`gaitfit.video.render.gait_phase`, phase 0 = right
  foot forward as in the model), its mean cycle fitted by least squares; the walks'
  cycles averaged with equal weight.

Tracking reads the file with numpy only (no JAX at track time).

Usage: ``python scripts/make_track_template.py [--out PATH] [--data DIR] [--check]``
(``--check``: exit 1 if the shipped file differs from the regenerated coefficients;
``tests/video/test_template.py`` runs the same comparison).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

OUT = ROOT / "gaitfit" / "video" / "data" / "template.npz"
NPH = 360  # phases sampled per cycle
NHARM = 8
#: The natural CMU walks the real template is built from (file names).
WALKS = ("02_01.c3d", "07_01.bvh", "08_02.bvh", "16_58.bvh", "39_10.bvh", "35_01.amc")
SOURCE = (
    "coef: Fourier coefficients (harmonics 0..8: a0, a1..a8 cos, b1..b8 sin) of the default "
    "(Table 3) WalkerParams() joints relative to Cm from gaitfit.model.walker.body_joints, "
    "360 phases; real: the mean gait cycle of the CMU walks " + ", ".join(WALKS) + "; "
    "torso units, body world axes (x forward, y up, z right), rounded to 6 decimals; "
    "regenerate with scripts/make_track_template.py"
)


def data_dir() -> Path:
    """The CMU walks: ``shared/data/external/cmu-mocap`` beside the checkout."""
    for d in (ROOT.parent / "shared", ROOT.parent.parent / "shared", Path("/work/shared")):
        if (d / "data" / "external" / "cmu-mocap").is_dir():
            return d / "data" / "external" / "cmu-mocap"
    return ROOT.parent / "shared" / "data" / "external" / "cmu-mocap"


def template_coefficients() -> np.ndarray:
    """``(2 * NHARM + 1, 13, 3)`` coefficients from the model (JAX), rounded to 6 decimals."""
    import jax

    from gaitfit.core.params import WalkerParams
    from gaitfit.model.walker import body_joints

    phis = np.arange(NPH) / NPH
    p = WalkerParams()
    t3 = np.asarray(jax.vmap(lambda f: body_joints(p, f))(phis), float)
    F = np.fft.rfft(t3, axis=0) / NPH
    k = NHARM
    c = np.concatenate([F[:1].real, 2 * F[1 : k + 1].real, -2 * F[1 : k + 1].imag])
    return np.round(c, 6) + 0.0  # + 0.0: no negative zeros


def _cm_fraction() -> float:
    """Where the thesis template's Cm (its origin) lies from the hip to the shoulder
    midpoint (the fraction of the torso; 0.5 for the default walker)."""
    from gaitfit.video.template import from_coefficients

    t = from_coefficients(template_coefficients())
    neck, pel = 0.5 * (t[:, 1] + t[:, 2]), 0.5 * (t[:, 7] + t[:, 8])
    return float(np.mean(-pel[:, 1] / (neck[:, 1] - pel[:, 1])))


def walk_cycle(traj) -> np.ndarray:
    """``(2 * NHARM + 1, 13, 3)`` mean gait cycle of one real 3D walk (not rounded).

    Body frame and torso units from :func:`gaitfit.video.render.placement`; the origin
    per frame is the Cm point (:func:`_cm_fraction` of the way from the hip to the
    shoulder midpoint); the per-frame phase from :func:`gaitfit.video.render.gait_phase`;
    coefficients by least squares over all frames."""
    from gaitfit.core.trajectory import Trajectory
    from gaitfit.model.camera import Camera
    from gaitfit.video.render import gait_phase, placement

    tr = traj.canonical()
    pl = placement(tr, Camera(), follow=False)
    q = np.asarray(tr.positions, float) @ pl.basis / pl.torso
    neck, pel = 0.5 * (q[:, 1] + q[:, 2]), 0.5 * (q[:, 7] + q[:, 8])
    q = q - (pel + _cm_fraction() * (neck - pel))[:, None, :]
    phase = gait_phase(Trajectory.from_array(q, fps=tr.fps, units="torso"))
    ok = np.isfinite(q).all(axis=(1, 2))
    ang = 2 * np.pi * np.outer(phase[ok], np.arange(1, NHARM + 1))
    B = np.concatenate([np.ones((ok.sum(), 1)), np.cos(ang), np.sin(ang)], axis=1)
    c = np.linalg.lstsq(B, q[ok].reshape(ok.sum(), -1), rcond=None)[0]
    return c.reshape(2 * NHARM + 1, 13, 3)


def real_coefficients(walks=WALKS, *, data=None) -> np.ndarray:
    """``(2 * NHARM + 1, 13, 3)`` mean cycle of ``walks`` (files in ``data``, default
    :func:`data_dir`), each walk weighted equally, rounded to 6 decimals.  Pass a subset
    to build a leave-one-out template."""
    from gaitfit import io as gio

    data = data_dir() if data is None else Path(data)
    if not walks:
        raise ValueError("real_coefficients needs at least one walk")
    cs = [walk_cycle(gio.read_trajectory(data / w)) for w in walks]
    return np.round(np.mean(cs, axis=0), 6) + 0.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--data", type=Path, default=None, help="folder of the CMU walks")
    ap.add_argument("--check", action="store_true", help="compare with the file, write nothing")
    a = ap.parse_args(argv)
    from gaitfit import runtime

    runtime.enable_float64()  # the shipped coefficients are float64 (as the tests compute them)
    coef = template_coefficients()
    real = real_coefficients(data=a.data)
    if a.check:
        with np.load(a.out) as z:
            same = all(
                k in z and z[k].shape == v.shape and np.array_equal(z[k], v)
                for k, v in (("coef", coef), ("real", real))
            )
        print("template up to date" if same else f"{a.out} differs from the regenerated one")
        return 0 if same else 1
    a.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        a.out,
        coef=coef,
        real=real,
        nharm=np.int64(NHARM),
        walks=np.array(WALKS),
        source=np.array(SOURCE),
    )
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
