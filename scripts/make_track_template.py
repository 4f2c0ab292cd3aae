"""Regenerate the tracker's labelling template, ``gaitfit/video/data/template.npz``.

The template is the default (Table 3) walker, ``WalkerParams()``, as Fourier
coefficients of its 13 joints relative to Cm over one gait cycle (torso units, body
world axes x forward, y up, z right): harmonics 0..8, rows ``a0, a1..a8`` (cos) and
``b1..b8`` (sin), each ``(13, 3)``; rounded to 6 decimals (max error 5e-7 torso units).
Tracking reads it with numpy only (no JAX at track time).

Usage: ``python scripts/make_track_template.py [--out PATH] [--check]``
(``--check``: exit 1 if the shipped file differs from the model's coefficients;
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
SOURCE = (
    "Fourier coefficients (harmonics 0..8: a0, a1..a8 cos, b1..b8 sin) of the default "
    "(Table 3) WalkerParams() joints relative to Cm from gaitfit.model.walker.body_joints, "
    "360 phases, torso units, body world axes (x forward, y up, z right), rounded to 6 "
    "decimals; regenerate with scripts/make_track_template.py"
)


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--check", action="store_true", help="compare with the file, write nothing")
    a = ap.parse_args(argv)
    from gaitfit import runtime

    runtime.enable_float64()  # the shipped coefficients are float64 (as the tests compute them)
    coef = template_coefficients()
    if a.check:
        shipped = np.load(a.out)["coef"]
        same = shipped.shape == coef.shape and np.array_equal(shipped, coef)
        print("template up to date" if same else f"{a.out} differs from the model")
        return 0 if same else 1
    a.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(a.out, coef=coef, nharm=np.int64(NHARM), source=np.array(SOURCE))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
