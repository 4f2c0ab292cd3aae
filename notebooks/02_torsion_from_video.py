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
# # Estimating the torsion index from a point-light video
#
# Step by step: render a typical male walker (pattern `1.10-4.00`: size ratio 1.10,
# torsion ratio 4:1) as a point-light video seen by the thesis's observer at 45° (right
# front), track the dots, inspect the labels against the renderer's truth, fit the walker
# to the 2D tracks, and read the indices with their uncertainty.
#
# Kept short for CI: 2 gait cycles at 30 fps (70 frames).  The fitter is still being
# tuned, so the fit tolerances below are loose but meaningful: Cm within 0.01 of the
# truth (0.524), the torsion ratio within 15 % of 4.0 and, above all, on the masculine
# side of 1:1 by more than three standard errors.

# %%
import os
import tempfile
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
import numpy as np  # noqa: E402
from IPython.display import Image, display  # noqa: E402

from gaitfit import JOINTS, Camera, GaitfitWarning  # noqa: E402
from gaitfit import plot as gp  # noqa: E402
from gaitfit.fitting import fit  # noqa: E402
from gaitfit.model.walker import synthesize  # noqa: E402
from gaitfit.model.patterns import pattern  # noqa: E402
from gaitfit.video.render import render_frames, render_video  # noqa: E402
from gaitfit.video.track import track_video_result  # noqa: E402

workdir = Path(tempfile.mkdtemp(prefix="gaitfit-nb02-"))

from gaitfit import runtime

runtime.enable_float64()  # the fits and the tight checks are float64 (gaitfit.runtime)

# %% [markdown]
# ## 1. Render
#
# Orthographic camera at azimuth 45°, 110 px per torso, 640×480, sensor noise SD 3
# (8-bit levels), lossless FFV1 in an MKV container.  `render_video` returns the truth:
# the image position and visibility of every joint in every frame.

# %%
truth_params = pattern("1.10-4.00")
walker = synthesize(truth_params, fps=30.0, cycles=2.0)
cam = Camera(azimuth_deg=45.0, scale=110.0, image_size=(640, 480))
video = workdir / "walker.mkv"
truth = render_video(walker, cam, video, noise=3.0, seed=1)
print(video, video.stat().st_size, "bytes,", truth.positions.shape[0], "frames")

frame0 = next(iter(render_frames(walker, cam, noise_sd=3.0, seed=1, truth=truth)))
fig, ax = plt.subplots(figsize=(6, 4.5))
ax.imshow(frame0, cmap="gray", vmin=0, vmax=255)
ax.set_title("frame 0 as rendered")
plt.show()

# %% [markdown]
# ## 2. Track
#
# Detect the dots (sub-pixel Gaussian centroids), link them into tracklets, and label
# the tracklets with joint names by fitting a walker template (which also estimates the
# viewing azimuth and the gait period).

# %%
tr = track_video_result(video, progress=False)
tracks = tr.trajectory
print(f"{tr.n_tracklets} tracklets -> {tr.n_tracks} labelled joints; "
      f"azimuth {tr.azimuth_deg:.1f} deg, period {tr.period_frames:.1f} frames")  # fmt: skip
print({j: round(c, 2) for j, c in tr.confidence.items()})

# %% [markdown]
# ### Inspect the labels
#
# A label is correct when the tracked position of a joint lies within 1.5 px of the
# renderer's true position of *that* joint.
#
# One thing cannot be told from these frames: under orthographic projection, with no
# occlusion, a walker seen from the right front (45°) and its mirror image seen from the
# left front (−45° = 315°) give *identical* videos (the mirror walker is the same gait
# half a cycle later).  So every left joint may come back labelled right and vice versa,
# with the azimuth reported as 315°; the tracker says so through a left/right confidence
# near 0.5.  None of the indices depends on which of the two is chosen (Cm, the size ratio
# and the torsion ratio are symmetric), so labels are scored here up to that one global
# swap.

# %%
mirror = [JOINTS.index(n.replace("r_", "@").replace("l_", "r_").replace("@", "l_")) for n in JOINTS]
pos = np.asarray(tracks.positions)
seen = np.all(np.isfinite(pos), axis=-1)
scores = {}
for label, order in (("as rendered", list(range(13))), ("mirrored", mirror)):
    d = np.linalg.norm(pos - truth.positions[:, order], axis=-1)
    scores[label] = ((seen & (d < 1.5)).sum() / max(seen.sum(), 1), d)
best = max(scores, key=lambda k: scores[k][0])
share, dist = scores[best]
correct = seen & (dist < 1.5)
coverage = seen.sum() / truth.visible.sum()
print(f"labels match the truth {best} (as rendered: {scores['as rendered'][0]:.1%}, "
      f"mirrored: {scores['mirrored'][0]:.1%}); tracker azimuth {tr.azimuth_deg:.0f} deg")  # fmt: skip
for j, name in enumerate(JOINTS):
    print(f"{name:11s} seen {seen[:, j].mean():5.1%}  correct {correct[:, j].sum() / max(seen[:, j].sum(), 1):6.1%}"
          f"  median error {np.nanmedian(np.where(seen[:, j], dist[:, j], np.nan)):.2f} px")  # fmt: skip
print(f"labelled and correct: {share:.1%} of tracked positions; coverage {coverage:.1%}")

fig, ax = plt.subplots(figsize=(6, 4.5))
ax.imshow(frame0, cmap="gray", vmin=0, vmax=255)
for j, name in enumerate(JOINTS):
    if seen[0, j]:
        ax.annotate(
            name, pos[0, j], color="yellow", fontsize=7, xytext=(4, -4), textcoords="offset points"
        )
ax.set_title("frame 0 with the tracker's labels")
plt.show()

# %%
assert share > 0.95, share
assert coverage > 0.90, coverage
az_err = min(abs(tr.azimuth_deg - 45.0), abs(tr.azimuth_deg - 315.0))  # 45 or its mirror
assert az_err < 15.0, tr.azimuth_deg
assert (best == "mirrored") == (abs(tr.azimuth_deg - 315.0) < abs(tr.azimuth_deg - 45.0))
assert tr.n_tracks == 13

# %% [markdown]
# ## 3. Fit
#
# The 2D fit estimates the walker together with an orthographic camera (azimuth,
# elevation, scale) and the walker's path in the image.

# %%
with warnings.catch_warnings():  # the warnings are printed with the indices below
    warnings.simplefilter("ignore", GaitfitWarning)
    res = fit(tracks)
gp.plot_trajectory(tracks, figure_at=[0, 35])
plt.show()
fig, ax = plt.subplots(figsize=(7, 6))
gp.plot_fit(tracks, res, ax=ax)
plt.show()
gp.plot_residuals(tracks, res)
plt.show()

# %% [markdown]
# ## 4. Read the uncertainty
#
# Each index comes with a standard error from the fit's covariance (delta method),
# inflated for the residuals' correlation in time; an index the data cannot pin down
# comes back `None` with a warning.

# %%
idx = res.indices
for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
    e = idx[k]
    print(f"{k:20s} {e['value']:.4f} ± {e['stderr']:.4f}")
print(
    "fitted azimuth",
    round(res.extra["azimuth_deg"], 1),
    "deg; rms",
    round(res.rms_residual, 3),
    "px",
)
for w in res.warnings:
    print("warning:", w)
result = res.to_json("walker.mkv")
fig, ax = plt.subplots(figsize=(7.5, 2.8))
gp.plot_scales(result, truth={"cm": float(truth_params.cm), "torsion_ratio": 4.0}, ax=ax)
plt.show()

# %%
cm, se_cm = idx["cm"]["value"], idx["cm"]["stderr"]
t, se_t = idx["torsion_ratio"]["value"], idx["torsion_ratio"]["stderr"]
assert cm is not None and abs(cm - float(truth_params.cm)) < 0.01, cm
assert t is not None and abs(t - 4.0) < 0.15 * 4.0, t
assert (t - 1.0) > 3 * se_t, (t, se_t)  # masculine motion, beyond doubt
assert res.rms_residual < 1.0, res.rms_residual  # px: sub-pixel tracking, model fits
fit_az = res.extra["azimuth_deg"]  # normalised to (-180, 180]
assert -180.0 < fit_az <= 180.0
assert min(abs(fit_az - 45.0), abs(fit_az + 45.0)) < 10.0, fit_az  # 45 deg or its mirror

# %% [markdown]
# ### A known camera
#
# When the camera's placement is known (`gaitfit analyze walker.mkv --azimuth 45
# --elevation 0`), pass it to the fit: the view is held fixed (no depth-mirror
# ambiguity) and the standard errors are conditional on it, so they can only shrink.
# Near the side view (0°/180°) and the front view (±90°) shoulder and hip yaw move the
# joints along the line of sight: the torsion ratio is then withheld with a
# "side view" / "front view" warning rather than reported wrongly.

# %%
with warnings.catch_warnings():
    warnings.simplefilter("ignore", GaitfitWarning)
    known = fit(tracks, azimuth_deg=45.0, elevation_deg=0.0)
kt = known.indices["torsion_ratio"]
print(f"torsion ratio, camera known: {kt['value']:.3f} ± {kt['stderr']:.3f}",
      f"(fitted view: {t:.3f} ± {se_t:.3f})")  # fmt: skip
assert abs(known.extra["azimuth_deg"] - 45.0) < 1e-4
assert kt["value"] is not None and abs(kt["value"] - 4.0) < 0.15 * 4.0, kt

# %% [markdown]
# ## 5. See it
#
# The tracked point-light walker (left) and the fitted figure (right).

# %%
gif = gp.animate_fit(tracks, res, workdir / "fit.gif", max_frames=35)
display(Image(filename=str(gif)))
