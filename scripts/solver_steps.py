"""LM steps and indices over the 9 real files and 10 synthetic fits, for one initial
damping: how ``gaitfit.fitting.solver.LAMBDA0`` was chosen (benchmarks/README.md, third session).

    python scripts/solver_steps.py                 # the default damping
    python scripts/solver_steps.py --lambda0 1e-3  # the second session's

Prints one line per problem (steps, converged, Cm, torsion ratio) and the total steps.
The real files come from ../shared/data/external (see scripts/real_data_table.py).
"""

from __future__ import annotations

import argparse
import importlib.util
import time
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import gaitfit.fitting as F
from gaitfit.core.trajectory import Trajectory
from gaitfit.fitting import solver
from gaitfit.model.camera import Camera, project
from gaitfit.model.patterns import PATTERNS, pattern
from gaitfit.model.walker import synthesize

_HERE = Path(__file__).resolve().parent


def _real_data_table():
    spec = importlib.util.spec_from_file_location("rd", _HERE / "real_data_table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rot(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lambda0", type=float, default=None, help="initial LM damping")
    a = ap.parse_args(argv)
    if a.lambda0 is not None:
        solver.LAMBDA0 = a.lambda0  # read when the solver is traced
    warnings.simplefilter("ignore")
    jax.config.update("jax_enable_x64", True)
    rd = _real_data_table()
    out, t0 = {}, time.perf_counter()
    for rel in rd.FILES:
        r = rd.analyse(rel)
        f = r["fit"]
        out[rel] = (f["iterations"], f["converged"], r["cm"]["value"], r["torsion_ratio"]["value"])
    rng = np.random.default_rng(0)
    for name in PATTERNS[::2]:
        tr = synthesize(pattern(name, torso_length=500.0), fps=30, cycles=3, units="mm")
        pos = tr.positions @ _rot(rng).T + rng.normal(scale=3, size=tr.positions.shape)
        r = F.fit(tr.with_positions(pos))
        out["3d " + name] = (r.iterations, r.converged, r.indices["cm"]["value"],
                             r.indices["torsion_ratio"]["value"])  # fmt: skip
        uv = np.asarray(project(Camera(azimuth_deg=45.0), jnp.asarray(tr.positions)))
        uv = uv + rng.normal(scale=2, size=uv.shape)
        r = F.fit(Trajectory(positions=uv, times=tr.times, coords="image", units="px"))
        out["2d " + name] = (r.iterations, r.converged, r.indices["cm"]["value"],
                             r.indices["torsion_ratio"]["value"])  # fmt: skip
    for k, (steps, ok, cm, tor) in out.items():
        fmt = lambda v: "null" if v is None else f"{v:.7f}"  # noqa: E731
        print(f"{k:34s} steps {steps:4d}  converged {ok!s:5s}  cm {fmt(cm)}  torsion {fmt(tor)}")
    print(f"lambda0 {solver.LAMBDA0:g}: total steps {sum(v[0] for v in out.values())} "
          f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip


if __name__ == "__main__":
    main()
