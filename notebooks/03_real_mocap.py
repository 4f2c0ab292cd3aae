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
# # Real motion capture: CMU and Kinect walkers
#
# The external recordings in `../shared/data/external` (see its README for sources and
# terms): CMU subject 2 trial 1 (Vicon markers, 120 Hz, mm) and KinectGait walkers
# (Kinect v1 skeletons, ~30 Hz, m, sex-labelled).  Real walkers are not the thesis's
# model, so there is no ground truth for Cm or the torsion ratio.  What we can check:
#
# - marker-based (model-free) indices from `gaitfit.indices`, against the README's rough
#   sanity values;
# - the fit against those: the period must agree with the autocorrelation period, the
#   fitted shoulder/hip size ratio with the markers' own width ratio.
#
# The fitter is still being tuned, and on these data it currently reports the torsion
# ratio as not identifiable (and fails outright on some Kinect clips), so the fit-based
# assertions are loose and accept a `null` where the fitter says it cannot tell.
# Clips are shortened (2 s) to keep the notebook fast.

# %%
import os
import warnings
from pathlib import Path

import jax

# persistent XLA cache (the one the CLI uses): it changes run time only, not results
jax.config.update(
    "jax_compilation_cache_dir",
    os.environ.get("GAITFIT_CACHE_DIR", os.path.expanduser("~/.cache/gaitfit/jax")),
)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from gaitfit import GaitfitError, GaitfitWarning  # noqa: E402
from gaitfit import indices as gi  # noqa: E402
from gaitfit import plot as gp  # noqa: E402
from gaitfit.app.analyze import analyze_trajectory, load_input  # noqa: E402
from gaitfit.fitting import fit  # noqa: E402


def repo_root(start: Path) -> Path:
    """The directory holding pyproject.toml, searching upwards (nbmake runs in notebooks/)."""
    for d in (start, *start.parents):
        if (d / "pyproject.toml").exists():
            return d
    raise FileNotFoundError("run this notebook inside the gaitfit repository")


EXTERNAL = repo_root(Path.cwd().resolve()) / ".." / "shared" / "data" / "external"
assert EXTERNAL.is_dir(), f"external data not found at {EXTERNAL.resolve()}"
EXTERNAL = EXTERNAL.resolve()


def direct(traj):
    """Model-free indices from the joints themselves."""
    amp = gi.rotation_amplitudes(traj)
    return {
        "period_s": gi.estimate_period(traj),
        "shoulder_hip_ratio": gi.shoulder_hip_ratio(traj),
        "cm_diagonals": gi.cm_from_trajectory(traj),
        "shoulder_yaw": amp["shoulder"][1],
        "hip_yaw": amp["hip"][1],
        "torsion_ratio": amp["shoulder"][1] / amp["hip"][1],
    }


def value(res, key):
    return res[key]["value"]

from gaitfit import runtime

runtime.enable_float64()  # the fits and the tight checks are float64 (gaitfit.runtime)


# %% [markdown]
# ## CMU subject 2, trial 1 (Vicon markers)
#
# The reader maps the 41-marker CMU set onto the 13 canonical joints (shoulder markers
# for the shoulders, waist markers for the hips ...).  The README's sanity values for
# the whole trial: pelvis yaw about ±7.9°, shoulder line about ±2.5°, marker shoulder width
# 356 mm against waist width 182 mm (ratio 1.96; waist markers are not hip joint
# centres, so s/(s+h) of these markers is not Cutting's Cm).

# %%
cmu_full = load_input(EXTERNAL / "cmu-mocap" / "02_01.c3d")
cmu = cmu_full.slice(0, 240)  # 2 s at 120 Hz
print(cmu_full.n_frames, "frames at", cmu_full.fps, "Hz,", cmu_full.units, "; using", cmu.n_frames)
d_cmu = direct(cmu)
pd.Series(d_cmu).round(3)

# %%
assert 0.9 < d_cmu["period_s"] < 1.4
assert 1.6 < d_cmu["shoulder_hip_ratio"] < 2.3  # README: 356 / 182 mm
assert d_cmu["hip_yaw"] > d_cmu["shoulder_yaw"]  # README: pelvis 7.9 deg, shoulders 2.5 deg
assert 4.0 < d_cmu["hip_yaw"] < 12.0

# %%
with warnings.catch_warnings():
    warnings.simplefilter("ignore", GaitfitWarning)
    fr_cmu = fit(cmu)
r_cmu = fr_cmu.to_json("02_01.c3d[0:240]")
for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
    print(f"{k:20s} {r_cmu[k]}")
print("rms", round(r_cmu["fit"]["rms_residual"], 2), r_cmu["fit"]["units"])
for w in r_cmu["warnings"]:
    print("warning:", w)

fig, axes = plt.subplots(1, 2, figsize=(12, 5))
gp.plot_fit(cmu, fr_cmu, ax=axes[0])
gp.plot_residuals(cmu, fr_cmu, ax=axes[1])
plt.show()

# %%
assert abs(value(r_cmu, "period_s") - d_cmu["period_s"]) < 0.1
assert r_cmu["fit"]["rms_residual"] < 30.0  # mm; today about 13 mm
shr = value(r_cmu, "shoulder_hip_ratio")
assert shr is None or abs(shr / d_cmu["shoulder_hip_ratio"] - 1) < 0.1
tr_cmu = value(r_cmu, "torsion_ratio")
assert tr_cmu is None or tr_cmu < 1.0  # if identified: hips twist more, as the markers say

# %% [markdown]
# ## KinectGait walkers
#
# Model-free indices for all six subjects (first 300 frames, ~10 s), with the sex
# labels of `person-data-subset.csv`.  (On the first 200 frames the autocorrelation
# period of Person019 comes out doubled, 2.2 s: an octave error of
# `estimate_period` on short, noisy clips.)  Kinect's hip joints are only 7–13 cm apart and
# its far-side limbs are inferred, so the size ratio is large and the yaws are noisy: a
# robustness test, not a ground truth for torsion.

# %%
kin_dir = EXTERNAL / "kinectgait"
sex = pd.read_csv(kin_dir / "person-data-subset.csv").set_index("Individual")["Gender"]
rows = []
clips = {}
for f in sorted(kin_dir.glob("Person*_walk1.txt")):
    person = f.name.split("_")[0]
    clips[person] = load_input(f)
    t = clips[person].slice(0, 300)
    rows.append({"person": person, "sex": sex[person], **direct(t)})
kin = pd.DataFrame(rows).set_index("person")
kin.round(3)

# %%
assert len(kin) == 6 and set(kin["sex"]) == {"M", "F"}
assert kin["period_s"].between(0.8, 1.6).all()
assert (kin["shoulder_hip_ratio"] > 1.5).all()  # Kinect hip joints sit close together

# %% [markdown]
# Fit one Kinect walker (Person009, F; first 200 frames).  Today the fitter converges on this clip but
# reports Cm, the size ratio and the torsion ratio as not identifiable; on other clips it
# can fail with a clean `GaitfitError` (shown, not hidden).

# %%
person = "Person009"
try:
    clip = clips[person].slice(0, 200)
    d_kin = direct(clip)
    r_kin = analyze_trajectory(clip, input_name=f"{person}_walk1.txt[0:200]")
except GaitfitError as e:
    r_kin = None
    print("fit failed:", e)
if r_kin is not None:
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
        print(f"{k:20s} {r_kin[k]}")
    for w in r_kin["warnings"]:
        print("warning:", w)

# %%
fig, ax = plt.subplots(figsize=(8, 3))
gp.plot_scales([r for r in (r_cmu, r_kin) if r is not None], ax=ax)
plt.show()

# %%
if r_kin is not None:
    assert abs(value(r_kin, "period_s") - d_kin["period_s"]) < 0.15
    cm_k = value(r_kin, "cm")
    assert cm_k is None or 0.3 < cm_k < 0.9
