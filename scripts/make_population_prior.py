"""Build the 2D fit's population prior (``gaitfit/fitting/data/population.json``).

Fits each real 3D walk of ``../shared/data/external/cmu-mocap`` (``131_01``, a stylised
start-walk-stop, is left out) with the 3D analysis model and stores its flexible leaves
(:data:`gaitfit.fitting.population.POP_KEYS`) plus, for the record, the limb
coefficients, rotation amplitudes, period and RMS residual.  The prior's mean and SD
are computed from these at use (:func:`gaitfit.fitting.population.population_stats`),
so a leave-one-out prior needs no refit.

    PYTHONPATH=$PWD python scripts/make_population_prior.py           # (re)write
    PYTHONPATH=$PWD python scripts/make_population_prior.py --check   # refit, compare

``--check`` exits 1 when a refit leaf differs from the file by more than ``--tol``
(deg; default 0.05).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from gaitfit import runtime
from gaitfit.io import read_trajectory
from gaitfit.io.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "gaitfit" / "fitting" / "data" / "population.json"
WALKS = ("02_01.c3d", "07_01.bvh", "08_02.bvh", "16_58.bvh", "35_01.amc", "39_10.bvh")


def data_dir() -> Path:
    """``shared/data/external/cmu-mocap`` next to the worktree (``../shared``)."""
    for base in (ROOT.parent / "shared", ROOT / "shared", ROOT.parent.parent / "shared"):
        d = base / "data" / "external" / "cmu-mocap"
        if d.is_dir():
            return d
    raise SystemExit("cannot find shared/data/external/cmu-mocap")


def build() -> dict:
    from gaitfit.fitting.population import POP_KEYS, walk_leaves

    d = data_dir()
    walks = {}
    for name in WALKS:
        walks[Path(name).stem] = walk_leaves(read_trajectory(d / name))
        print(
            name,
            {k: np.round(walks[Path(name).stem][k], 2).tolist() for k in POP_KEYS[:1]},
            flush=True,
        )
    return {
        "source": "CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu), "
        + ", ".join(WALKS)
        + "; fitted by gaitfit.fitting.population.walk_leaves",
        "keys": list(POP_KEYS),
        "walks": walks,
    }


def main(argv=None) -> int:
    runtime.configure()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="refit and compare with the file")
    ap.add_argument("--tol", type=float, default=0.05)
    a = ap.parse_args(argv)
    from gaitfit.fitting.population import POP_KEYS

    new = build()
    if a.check:
        old = json.loads(OUT.read_text())
        bad = []
        for name, leaves in new["walks"].items():
            for k in POP_KEYS:
                diff = np.max(np.abs(np.asarray(leaves[k]) - np.asarray(old["walks"][name][k])))
                if not diff <= a.tol:
                    bad.append(f"{name} {k}: {diff:.3g}")
        print("population prior reproduced" if not bad else "differs: " + "; ".join(bad))
        return 1 if bad else 0
    with atomic_path(OUT) as tmp:
        tmp.write_text(json.dumps(new, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
