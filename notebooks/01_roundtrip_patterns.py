# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Round-trip validation over the nine Table 4 patterns
#
# For each pattern (and a few exaggerations of the typical male and female walkers)
# `gaitfit.app.analyze.roundtrip` synthesizes the walker in millimetres (torso 500 mm), turns
# it to a random orientation at a random place, optionally adds Gaussian noise, fits it
# without being told anything, and compares the fitted indices with the truth.
#
# Kept short on purpose (1.5 gait cycles at 30 fps, 52 frames a walker) so the notebook
# runs in CI.  The fitter is still being tuned; the tolerances asserted below are the
# ones it meets today with margin (noise-free: Cm within 0.005, torsion ratio within 5 %,
# size ratio within 2 %) and they are tight enough to catch a broken model or fitter.

# %%
import os

import jax

# persistent XLA cache (the same one the CLI uses): results do not depend on it, only the
# time to run the notebook a second time
jax.config.update(
    "jax_compilation_cache_dir",
    os.environ.get("GAITFIT_CACHE_DIR", os.path.expanduser("~/.cache/gaitfit/jax")),
)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from gaitfit import plot as gp  # noqa: E402
from gaitfit.app.analyze import roundtrip  # noqa: E402
from gaitfit.model.patterns import PATTERN_DESCRIPTIONS, PATTERNS  # noqa: E402

CYCLES, FPS = 1.5, 30.0

from gaitfit import runtime

runtime.enable_float64()  # the fits and the tight checks are float64 (gaitfit.runtime)

# %% [markdown]
# ## The nine patterns, noise-free

# %%
runs = {}
for i, name in enumerate(PATTERNS):
    runs[(name, 0.0, 0.0)] = roundtrip(name, cycles=CYCLES, fps=FPS, seed=i)


def row(res):
    est, tru = res["estimate"], res["truth"]
    out = {"pattern": res["pattern"], "exaggerate %": res["exaggerate_percent"]}
    out["noise mm"] = res["noise"]
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        out[f"{k} true"] = tru[k]
        out[f"{k} fit"] = est[k]["value"]
        out[f"{k} se"] = est[k]["stderr"]
    out["rms mm"] = est["fit"]["rms_residual"]
    return out


table = pd.DataFrame([row(r) for r in runs.values()])
table.round(4)

# %%
for name in PATTERNS:
    res = runs[(name, 0.0, 0.0)]
    err = res["error"]
    assert err["cm"] is not None and abs(err["cm"]) < 0.005, (name, err["cm"])
    tr = res["truth"]["torsion_ratio"]
    assert err["torsion_ratio"] is not None and abs(err["torsion_ratio"]) < 0.05 * tr, name
    shr = res["truth"]["shoulder_hip_ratio"]
    assert abs(err["shoulder_hip_ratio"]) < 0.02 * shr, name
    assert res["estimate"]["fit"]["converged"], name
print("all nine patterns recovered:", ", ".join(PATTERN_DESCRIPTIONS[n] for n in PATTERNS))

# %% [markdown]
# The recovered walkers on the two scales (filled: fit with ±1 stderr, open: truth).
# The nine patterns fall on three torsion ratios (1:4, 1:1, 4:1) and three centers of
# moment (49.5 %, 51 %, 52.4 %).

# %%
res_list = [r["estimate"] for r in runs.values()]
fig, ax = plt.subplots(figsize=(8, 3.2))
gp.plot_scales(
    res_list,
    labels=list(PATTERNS),
    truth=[
        {"cm": r["truth"]["cm"], "torsion_ratio": r["truth"]["torsion_ratio"]}
        for r in runs.values()
    ],
    ax=ax,
)
plt.show()

# %% [markdown]
# ## Exaggeration
#
# `exaggerate(params, pct)` grows the sex-typical rotation (shoulders for a male walker,
# hips for a female one) by `pct` percent and moves the size ratio away from the
# androgynous 1.04.  The fitted torsion ratio must move with it, in the right
# direction, and match the truth.

# %%
for name in ("1.10-4.00", "0.98-0.25"):
    for pct in (50.0, 100.0):
        runs[(name, pct, 0.0)] = roundtrip(name, exaggerate=pct, cycles=CYCLES, fps=FPS, seed=7)
ex = pd.DataFrame(
    [row(r) for k, r in runs.items() if k[1] > 0 or k[0] in ("1.10-4.00", "0.98-0.25")]
)
ex.round(4)

# %%
for name, sign in (("1.10-4.00", +1), ("0.98-0.25", -1)):
    fitted = [
        runs[(name, pct, 0.0)]["estimate"]["torsion_ratio"]["value"] for pct in (0.0, 50.0, 100.0)
    ]
    truth = [runs[(name, pct, 0.0)]["truth"]["torsion_ratio"] for pct in (0.0, 50.0, 100.0)]
    print(
        name,
        "torsion ratio fit",
        [round(v, 3) for v in fitted],
        "truth",
        [round(v, 3) for v in truth],
    )
    assert all(sign * (b - a) > 0 for a, b in zip(fitted, fitted[1:], strict=False))
    for f, t in zip(fitted, truth, strict=True):
        assert abs(f - t) < 0.05 * t

# %% [markdown]
# ## With noise: reading the uncertainty
#
# 3 mm of Gaussian noise on every coordinate (a good optical system).  The standard
# errors are from the fit's covariance, inflated for correlated residuals, so the errors
# should be within a few standard errors; we assert within 4 stderr, or within 5 % for
# the torsion ratio and 0.005 for Cm if the stderr is smaller than that.

# %%
for name in ("1.10-4.00", "0.98-0.25"):
    runs[(name, 0.0, 3.0)] = roundtrip(name, noise=3.0, cycles=CYCLES, fps=FPS, seed=11)
noisy = pd.DataFrame([row(r) for k, r in runs.items() if k[2] > 0])
noisy.round(4)

# %%
for name in ("1.10-4.00", "0.98-0.25"):
    res = runs[(name, 0.0, 3.0)]
    for k, floor in (("cm", 0.005), ("torsion_ratio", 0.05 * res["truth"]["torsion_ratio"])):
        e, se = res["error"][k], res["estimate"][k]["stderr"]
        assert e is not None and se is not None and se > 0, (name, k)
        print(f"{name} {k}: error {e:+.4f}, stderr {se:.4f}, error/stderr {e / se:+.2f}")
        assert abs(e) < max(4 * se, floor), (name, k, e, se)
    # the noise level comes back as the residual RMS (3D distance of 3 mm per axis: 5.2 mm)
    rms = res["estimate"]["fit"]["rms_residual"]
    assert 3.0 < rms < 8.0, rms
