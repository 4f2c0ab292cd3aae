"""Calibrate the 2D fit's model error on real walkers (``gaitfit/fitting/data/model_error.json``).

Each CMU walk of ``../shared/data/external/cmu-mocap`` (the six of the population
prior) is projected exactly at 30 fps (every 4th frame of 120 Hz) at azimuths 30, 45,
60, 120, 135 and 150 deg, with 1 px of Gaussian position noise (a tracked dot's
error), and fitted in 2D with the view given and with it fitted, **leaving the walk out
of the population prior** (as for a stranger's video).  Each index is compared with
the walk's direct 3D measure (:func:`gaitfit.direct.direct_indices`).  Over the views
where the fit adds the model error (``extra["model_error"]``: the thesis stage's
residuals correlated in time) the model error of an index, apart for the view given and
fitted, is fitted as

    error^2 - stderr_fit^2 - stderr_direct^2 = c0^2 + c1^2 cot^2(azimuth)

(non-negative least squares), with ``stderr_fit`` the fit's statistical stderr
(``extra["stderr_statistical"]``).
The script also reports the leave-one-walker-out check of the calibration itself: sigma
from five walks, the sixth walk's +-1 and +-2 stderr coverage with it.

    PYTHONPATH=$PWD python scripts/make_model_error.py [--jobs 2]           # (re)write
    PYTHONPATH=$PWD python scripts/make_model_error.py --check              # compare

``--check`` exits 1 when a refit sigma differs from the file's by more than 10 %.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
OUT = ROOT / "gaitfit" / "fitting" / "data" / "model_error.json"
AZIMUTHS = (30.0, 45.0, 60.0, 120.0, 135.0, 150.0)
NOISE_PX = 1.0
STRIDE = 4


def walk_rows(name: str) -> list[dict]:
    """Every view's fit of one walk (population prior without it) against direct."""
    from gaitfit import runtime

    runtime.configure()
    from make_population_prior import data_dir
    from validate_video import every_nth

    from gaitfit.core.trajectory import Trajectory
    from gaitfit.direct import direct_indices
    from gaitfit.fitting import FitOptions, fit
    from gaitfit.fitting.model_error import INDEX_PATHS, entry_at
    from gaitfit.io import read_trajectory
    from gaitfit.model.camera import Camera
    from gaitfit.video.render import render_truth

    t3 = every_nth(read_trajectory(data_dir() / name).canonical(), STRIDE)
    ref = direct_indices(t3)
    stem = Path(name).stem
    opts = FitOptions(population_exclude=(stem,))
    rows = []
    for az in AZIMUTHS:
        truth = render_truth(t3, Camera(azimuth_deg=az, image_size=(640, 480)))
        rng = np.random.default_rng(int(az))
        pos = np.asarray(truth.positions, float)
        pos = pos + rng.normal(scale=NOISE_PX, size=pos.shape)
        obs = Trajectory(
            positions=pos, times=np.asarray(t3.times), fps=t3.fps, units="px", coords="image"
        )
        for known in (True, False):
            kw = {"azimuth_deg": az, "elevation_deg": 0.0} if known else {"azimuth_hint": az}
            res = fit(obs, options=opts, **kw)
            row = {"walk": stem, "azimuth": az, "known": known}
            row["model_error"] = bool(res.extra["model_error"])
            stat = res.extra["stderr_statistical"]
            for path in (*INDEX_PATHS, "torsion_ratio"):
                v, d = entry_at(res.indices, path), entry_at(ref, path)
                row[path] = dict(
                    value=v["value"], stderr=stat[path], direct=d["value"], direct_se=d["stderr"]
                )
            rows.append(row)
    return rows


def _cot(az_deg: float) -> float:
    return abs(np.cos(np.radians(az_deg))) / max(abs(np.sin(np.radians(az_deg))), 1e-6)


def terms_of(rows, paths) -> dict:
    """The model error's terms ``{"given"|"fitted": {path: (c0, c1)}}`` over ``rows``
    (model error added): ``error^2 - stderr_fit^2 - stderr_direct^2 = c0^2 + c1^2
    cot^2 a``, non-negative least squares (``scipy.optimize.nnls``) per index and view
    kind; the torsion ratio's relative to the direct ratio (``torsion_ratio_rel``)."""
    from scipy.optimize import nnls

    out = {}
    for view in ("given", "fitted"):
        out[view] = {}
        for path in (*paths, "torsion_ratio"):
            X, y = [], []
            for r in rows:
                e = r[path]
                if r["known"] != (view == "given") or not r["model_error"]:
                    continue
                if None in (e["value"], e["stderr"], e["direct"]):
                    continue
                scale = abs(e["direct"]) if path == "torsion_ratio" else 1.0
                if scale > 0:
                    dse = e["direct_se"] or 0.0
                    d2 = (e["value"] - e["direct"]) ** 2 - e["stderr"] ** 2 - dse**2
                    X.append([1.0, _cot(r["azimuth"]) ** 2])
                    y.append(d2 / scale**2)
            key = "torsion_ratio_rel" if path == "torsion_ratio" else path
            if len(y) >= 2:
                c2 = nnls(np.asarray(X), np.asarray(y))[0]
                out[view][key] = [float(np.sqrt(c2[0])), float(np.sqrt(c2[1]))]
            else:
                out[view][key] = [0.0, 0.0]
    return out


def coverage(rows, terms, paths) -> dict:
    """+-1 and +-2 stderr coverage (model error added) of each index over ``rows``."""
    from gaitfit.fitting.model_error import entry_at, sigma_at, widen

    out = {}
    for path in (*paths, "torsion_ratio"):
        z = []
        for r in rows:
            e = r[path]
            if e["value"] is None or e["stderr"] is None or e["direct"] is None:
                continue
            if r["model_error"] and terms:
                ind = {p: {} for p in ("shoulder_rotation_deg", "hip_rotation_deg")}
                for p in (*paths, "torsion_ratio"):
                    top, _, ax = p.partition(".")
                    entry = {"value": r[p]["value"], "stderr": r[p]["stderr"]}
                    if ax:
                        ind[top][ax] = entry
                    else:
                        ind[top] = entry
                wide = widen(ind, sigma_at(r["azimuth"], r["known"], terms))
                se = entry_at(wide, path)["stderr"]
            else:
                se = e["stderr"]
            se = float(np.hypot(se, e["direct_se"] or 0.0))
            z.append(abs(e["value"] - e["direct"]) / se if se > 0 else np.inf)
        z = np.asarray(z)
        c1, c2 = (float(np.mean(z <= k)) if z.size else None for k in (1, 2))
        out[path] = dict(n=int(z.size), cover1=c1, cover2=c2)
    return out


def build(jobs: int, rows_file=None) -> dict:
    from make_population_prior import WALKS

    from gaitfit.fitting.model_error import INDEX_PATHS

    if rows_file is not None and Path(rows_file).is_file():
        rows = json.loads(Path(rows_file).read_text())
    else:
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as ex:
            rows = [r for rs in ex.map(walk_rows, WALKS) for r in rs]
        if rows_file is not None:
            Path(rows_file).write_text(json.dumps(rows))
    terms = terms_of(rows, INDEX_PATHS)
    walks = sorted({r["walk"] for r in rows})
    loo = {}
    for w in walks:
        t5 = terms_of([r for r in rows if r["walk"] != w], INDEX_PATHS)
        loo[w] = coverage([r for r in rows if r["walk"] == w], t5, INDEX_PATHS)
    pooled = {}
    for path in (*INDEX_PATHS, "torsion_ratio"):
        n = sum(loo[w][path]["n"] for w in walks)
        pooled[path] = {
            k: (
                sum(loo[w][path][k] * loo[w][path]["n"] for w in walks if loo[w][path]["n"]) / n
                if n
                else None
            )
            for k in ("cover1", "cover2")
        }
    raw = coverage(rows, {}, INDEX_PATHS)
    return {
        "source": "leave-one-walker-out 2D fits of the CMU walks "
        + ", ".join(WALKS)
        + f" at azimuths {list(AZIMUTHS)} deg, {NOISE_PX} px noise, every {STRIDE}th frame, "
        "view given and fitted; scripts/make_model_error.py",
        "model": "sigma^2 = c0^2 + (c1 cot(azimuth))^2, terms [c0, c1] per index and view",
        "terms": terms,
        "rows": len(rows),
        "rows_with_model_error": int(sum(r["model_error"] for r in rows)),
        "coverage_statistical_only": raw,
        "coverage_leave_one_walker_out": pooled,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="refit and compare with the file")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--rows", help="keep the fits' rows in this JSON file (reused if there)")
    a = ap.parse_args(argv)
    new = build(max(1, a.jobs), a.rows)
    print(json.dumps({k: new[k] for k in ("terms", "rows", "rows_with_model_error")}))
    for name in ("coverage_statistical_only", "coverage_leave_one_walker_out"):
        print(name)
        for path, c in new[name].items():
            if c["cover1"] is None:
                print(f"  {path:26s} no views (withheld, or no direct measure)")
            else:
                print(f"  {path:26s} +-1 se {c['cover1']:.2f}  +-2 se {c['cover2']:.2f}")
    if a.check:
        old = json.loads(OUT.read_text())["terms"]
        bad = [
            (view, p)
            for view, t in new["terms"].items()
            for p, c in t.items()
            if not np.allclose(c, old[view][p], rtol=0.1, atol=1e-3 * max(1.0, max(old[view][p])))
        ]
        if bad:
            print("differs from the file:", bad)
            return 1
        print("model_error.json reproduced")
        return 0
    from gaitfit.io.atomic import atomic_path

    with atomic_path(OUT) as tmp:
        Path(tmp).write_text(json.dumps(new, indent=1) + "\n")
    print("wrote", OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
