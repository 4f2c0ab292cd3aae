"""Coverage of the fit's +-1 stderr intervals on realistic synthetic walkers (issue 13).

Usage: ``python scripts/coverage.py [--trials 200] [--seed 0] [--noise-mm 5] [--json]``.
Each trial is a random flexible walker (:func:`gaitfit.model.realistic.random_walker`:
torso phase lags up to 60 deg, second harmonics, hip axial rotation, perturbed and
asymmetric limbs), 4.5 s at 30 fps in mm with isotropic noise, fitted by
:func:`gaitfit.fitting.fit`; the truths follow the analysis model's index definitions.
Prints, per index, the fraction of trials whose interval covers the truth (a calibrated
stderr gives 0.68), the median relative error and the z-scores' median and SD.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from gaitfit.errors import GaitfitError

INDICES = ("cm", "torsion_ratio", "shoulder_yaw", "hip_yaw")


def _truths(w) -> dict:
    """The true indices of a :class:`~gaitfit.model.realistic.RealisticWalker`."""
    return {
        "cm": w.cm,
        "torsion_ratio": w.torsion_ratio,
        "shoulder_yaw": w.shoulder_yaw,
        "hip_yaw": w.hip_yaw,
    }


def _entry(res, name):
    e = {
        "cm": res.indices["cm"],
        "torsion_ratio": res.indices["torsion_ratio"],
        "shoulder_yaw": res.indices["shoulder_rotation_deg"]["y"],
        "hip_yaw": res.indices["hip_rotation_deg"]["y"],
    }[name]
    if e["value"] is None or e["stderr"] is None:
        return np.nan, np.nan
    return float(e["value"]), float(e["stderr"])


def run_trials(n: int, seed: int = 0, noise_mm: float = 5.0, fps: float = 30.0) -> dict:
    """``{index: (n, 3) array of (value, stderr, truth)}`` over ``n`` trials (NaN where
    the fit withheld an index)."""
    from gaitfit.core.trajectory import Trajectory
    from gaitfit.fitting import fit
    from gaitfit.model.realistic import random_walker, realistic_trajectory

    rng = np.random.default_rng(seed)
    out = {k: [] for k in INDICES}
    for _ in range(n):
        w = random_walker(rng)
        tr = realistic_trajectory(w, fps=fps, duration_s=4.5)
        pos = tr.positions + rng.normal(size=tr.positions.shape) * noise_mm / np.sqrt(3)
        tr = Trajectory(
            positions=pos, times=tr.times, joints=tr.joints, fps=fps, units="mm", coords="world"
        )
        res = fit(tr, up=1)
        truth = _truths(w)
        for k in INDICES:
            out[k].append((*_entry(res, k), truth[k]))
    return {k: np.asarray(v) for k, v in out.items()}


def run_views(
    n: int, azimuths, seed: int = 0, noise_px: float = 1.0, fps: float = 30.0, known=False
) -> dict:
    """2D (issue 14 item 4): each of ``n`` random flexible walkers projected exactly
    (:func:`gaitfit.video.render.render_truth`, orthographic, 100 px per torso) at every
    azimuth, Gaussian pixel noise added, fitted in 2D (``known``: the camera given).
    Returns ``{azimuth: {index: (n, 3) array}}`` as :func:`run_trials`."""
    from gaitfit.core.trajectory import Trajectory
    from gaitfit.fitting import fit
    from gaitfit.model.camera import Camera
    from gaitfit.model.realistic import random_walker, realistic_trajectory
    from gaitfit.video.render import render_truth

    rng = np.random.default_rng(seed)
    out = {float(a): {k: [] for k in INDICES} for a in azimuths}
    for _ in range(n):
        w = random_walker(rng)
        t3 = realistic_trajectory(w, fps=fps, duration_s=4.5)
        truth = _truths(w)
        for az in azimuths:
            img = render_truth(t3, Camera(azimuth_deg=float(az), image_size=(640, 480)))
            pos = np.asarray(img.positions, float)
            pos = pos + rng.normal(scale=noise_px, size=pos.shape)
            obs = Trajectory(positions=pos, times=t3.times, fps=fps, units="px", coords="image")
            kw = {"azimuth_deg": float(az), "elevation_deg": 0.0} if known else {}
            try:
                res = fit(obs, **kw)
            except GaitfitError:
                for k in INDICES:
                    out[float(az)][k].append((np.nan, np.nan, truth[k]))
                continue
            for k in INDICES:
                out[float(az)][k].append((*_entry(res, k), truth[k]))
    return {a: {k: np.asarray(v) for k, v in d.items()} for a, d in out.items()}


def summarise(trials: dict) -> dict:
    """Per index: ``n`` (reported), ``coverage``, ``median_rel_err``, ``z_median``,
    ``z_sd``, ``withheld``."""
    out = {}
    for k, a in trials.items():
        v, s, t = a[:, 0], a[:, 1], a[:, 2]
        ok = np.isfinite(v) & np.isfinite(s) & (s > 0)
        z = (v[ok] - t[ok]) / s[ok]
        out[k] = {
            "n": int(ok.sum()),
            "withheld": int((~ok).sum()),
            "coverage": float(np.mean(np.abs(z) <= 1.0)) if ok.any() else float("nan"),
            "median_rel_err": (
                float(np.median(np.abs(v[ok] - t[ok]) / np.abs(t[ok])))
                if ok.any()
                else float("nan")
            ),
            "z_median": float(np.median(z)) if ok.any() else float("nan"),
            "z_sd": float(np.std(z)) if ok.any() else float("nan"),
        }
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise-mm", type=float, default=5.0)
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument(
        "--views", nargs="*", type=float, default=None, help="2D: azimuths (deg; bare: 0-180 by 15)"
    )
    ap.add_argument("--noise-px", type=float, default=1.0, help="2D: pixel noise SD")
    ap.add_argument("--known", action="store_true", help="2D: the camera given to the fit")
    a = ap.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    t0 = time.perf_counter()
    if a.views is not None:
        views = a.views or list(range(0, 181, 15))
        per = run_views(a.trials, views, a.seed, a.noise_px, known=a.known)
        print(
            "| azimuth | "
            + " | ".join(f"{k}: within 1 se (n), median rel err" for k in INDICES)
            + " |"
        )
        print("|---" * (1 + len(INDICES)) + "|")
        for az, tr in per.items():
            sm = summarise(tr)
            cells = [
                f"{sm[k]['coverage']:.2f} ({sm[k]['n']}), {sm[k]['median_rel_err']:.3f}"
                if sm[k]["n"]
                else f"withheld ({sm[k]['withheld']})"
                for k in INDICES
            ]
            print(f"| {az:g} | " + " | ".join(cells) + " |", flush=True)
        print(f"wall {time.perf_counter() - t0:.0f} s")
        return
    summ = summarise(run_trials(a.trials, a.seed, a.noise_mm))
    summ["wall_s"] = time.perf_counter() - t0
    if a.json:
        print(json.dumps(summ))
        return
    for k in INDICES:
        s = summ[k]
        print(
            f"{k:14s} n={s['n']:4d} withheld={s['withheld']:3d} coverage={s['coverage']:.3f} "
            f"median |rel err|={s['median_rel_err']:.4f} z median={s['z_median']:+.2f} "
            f"z sd={s['z_sd']:.2f}"
        )
    print(f"wall {summ['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
