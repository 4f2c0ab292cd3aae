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
# # The thesis's figures, reproduced from the code
#
# McLaughlin (1994), after Cutting (1978) and Cutting, Proffitt & Kozlowski (1978).
# Everything here is the pure forward model (`gaitfit.model.walker`, `gaitfit.model.patterns`,
# `gaitfit.indices`): no fitting, so the assertions are tight.
#
# - **Figure 1**: shoulder and hip movement during the walk cycle.
# - **Figure 3**: centers of moment and gravity.
# - **Figure 6**: measuring shoulder excursion (Table 1's excursion ellipses).
# - **Table 4**: the nine patterns side by side.
# - **Figures 9–13**: the motion patterns on the five actor models (`gaitfit.stimuli`).

# %%
import jax
import matplotlib.pyplot as plt
import numpy as np

from gaitfit import JOINTS
from gaitfit import plot as gp
from gaitfit.indices import cm_from_trajectory, table1_excursions, table2_from_table1
from gaitfit.model.walker import body_joints, rotation_angles, synthesize
from gaitfit.core.params import TABLE2
from gaitfit.model.patterns import PATTERN_DESCRIPTIONS, PATTERNS, pattern

J = {n: i for i, n in enumerate(JOINTS)}


def joints_at(params, phi):
    """The 13 joints relative to Cm (torso units, x forward, y up, z right)."""
    return np.asarray(body_joints(params, phi))

from gaitfit import runtime

runtime.enable_float64()  # the fits and the tight checks are float64 (gaitfit.runtime)


# %% [markdown]
# ## Figure 1 — shoulder and hip movement during the walk cycle
#
# "As the actor stands on the right foot, the single support condition, the right hip is
# up and the right shoulder is down ... As the left foot swings forward and the actor
# enters the double support condition ... the right hip moves back while the right
# shoulder moves forward."  Phase 0 is right-foot-forward double support, 1/4 right
# single support, 1/2 left-foot-forward double support.

# %%
male = pattern("table2-male")
fig, ax = plt.subplots(figsize=(7, 3.6))
gp.plot_shoulder_hip_movement(male, ax=ax)
plt.show()

# %%
q = joints_at(male, 0.25)  # right single support
right_hip_up = q[J["r_hip"], 1] - q[J["l_hip"], 1]
right_shoulder_up = q[J["r_shoulder"], 1] - q[J["l_shoulder"], 1]
q = joints_at(male, 0.5)  # left foot forward, double support
right_hip_fwd = q[J["r_hip"], 0] - q[J["l_hip"], 0]
right_shoulder_fwd = q[J["r_shoulder"], 0] - q[J["l_shoulder"], 0]
print(
    f"right single support: right hip {right_hip_up:+.4f}, right shoulder {right_shoulder_up:+.4f}"
)
print(
    f"left-foot-forward: right hip {right_hip_fwd:+.4f}, right shoulder {right_shoulder_fwd:+.4f}"
)
assert right_hip_up > 0 and right_shoulder_up < 0
assert right_hip_fwd < 0 and right_shoulder_fwd > 0
# the rotation amplitudes are Table 2's
ang = rotation_angles(male, 0.25)
assert np.isclose(float(ang["hip"][0]), TABLE2["male"]["hip"][0])
assert np.isclose(float(ang["shoulder"][0]), -TABLE2["male"]["shoulder"][0])

# %% [markdown]
# ## Figure 3 — centers of moment and gravity
#
# The center of moment is the crossing of the diagonals right shoulder – left hip and
# left shoulder – right hip; Formula (1) gives it as `Cm = s / (s + h)`.  The thesis
# gives no number for the centre of gravity; the figure marks the cycle-mean centroid of
# the 13 points in its place.  While the torso twists the two diagonals are skew lines in
# 3D; `cm_from_trajectory` takes their closest approach, within 0.0005 of Formula (1).  The male Cm (52 % of the torso from the shoulders) is lower,
# closer to the centre of gravity, than the female one (49 %).

# %%
fig, ax = plt.subplots(figsize=(6, 4.5))
gp.plot_center_of_moment(("1.10-4.00", "0.98-0.25"), ax=ax)
plt.show()

# %%
cms, gaps = {}, {}
for name in ("1.10-4.00", "0.98-0.25"):
    p = pattern(name)
    still = p.replace(shoulder_rotation_deg=(0.0, 0.0, 0.0), hip_rotation_deg=(0.0, 0.0, 0.0))
    cm_still = cm_from_trajectory(synthesize(still, fps=30, cycles=1))  # diagonals cross
    cm_diag = cm_from_trajectory(synthesize(p, fps=30, cycles=1))  # rotating: nearly cross
    formula = float(p.shoulder_width / (p.shoulder_width + p.hip_width))
    cms[name] = cm_diag
    phis = np.linspace(0, 1, 36)
    centroid = np.mean([joints_at(p, f).mean(0) for f in phis], axis=0)
    gaps[name] = abs(centroid[1])  # Cm is the origin of body_joints
    print(f"{name}: Cm diagonals {cm_diag:.6f}, Formula (1) {formula:.6f}, "
          f"Cm to centroid {gaps[name]:.3f} torso")  # fmt: skip
    assert abs(cm_still - formula) < 1e-9
    assert abs(cm_diag - formula) < 5e-4  # skew diagonals while the torso twists
assert abs(cms["1.10-4.00"] - 0.52) < 0.005 and abs(cms["0.98-0.25"] - 0.49) < 0.006
assert gaps["1.10-4.00"] < gaps["0.98-0.25"]  # male Cm closer to the centre of gravity

# %% [markdown]
# ## Figure 6 — measuring shoulder excursion (Table 1)
#
# Seen from the side (walking to the right), the right shoulder and hip trace ellipses
# about their mean positions, counter-clockwise.  Table 1: shoulder x-excursion 4 % of
# the step for males (1 % for females), hips the reverse; y-excursions 1/5 (shoulders)
# and 1/4 (hips) of the x-excursions.  The model builds its Table 2 rotations from these
# through Formula (2), so its excursions must come back close to Table 1's: within 8 % in
# x and 6 % in y.  The residual is not noise: Table 2's yaws come from Formula (2) read with
# the x-excursion as a drop (6.44°, where `asin(x / s)` would give 6.89°, see
# `table2_from_table1`), and the model's half widths are 0.419 (shoulders) and 0.381
# (hips) torso for a 1.10 size ratio, not Cutting's 0.4 for both.

# %%
fig, ax = plt.subplots(figsize=(7, 4.5))
gp.plot_excursion_ellipses(("table2-male", "table2-female"), ax=ax)
plt.show()

# %%
phis = np.linspace(0, 1, 361)
for sex in ("male", "female"):
    p = pattern(f"table2-{sex}")
    b = np.asarray(jax.vmap(lambda f, p=p: body_joints(p, f))(phis))
    ref = table1_excursions(float(p.step), sex)
    for part in ("shoulder", "hip"):
        xy = b[:, J[f"r_{part}"], :2]
        half = np.ptp(xy, axis=0) / 2
        x, y = xy[:, 0] - xy[:, 0].mean(), xy[:, 1] - xy[:, 1].mean()
        area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])  # > 0: counter-clockwise
        print(f"{sex} {part}: x {half[0]:.4f} (Table 1 {ref[part]['x']:.4f}), "
              f"y {half[1]:.4f} (Table 1 {ref[part]['y']:.4f}), area {area:+.2e}")  # fmt: skip
        assert abs(half[0] / ref[part]["x"] - 1) < 0.08
        assert abs(half[1] / ref[part]["y"] - 1) < 0.06
        assert area > 0

# %% [markdown]
# The female shoulder's x-excursion used to be the exception (0.0155 against Table 1's
# 0.012, 29 % over): the shoulder lean then varied as `A sin²`, a forward sway of the same
# size as the female shoulder's whole excursion.  The lean is now constant, as Cutting's
# `calc_lean` (docs/conventions.md, "Fidelity decisions"), and the pitch no longer
# changes the excursion at all (checked here).  Formula (2) maps Table 1 to Table 2
# within 0.01°:

# %%
p = pattern("table2-female")
flat = p.replace(shoulder_rotation_deg=(*np.asarray(p.shoulder_rotation_deg)[:2], 0.0))
b = np.asarray(jax.vmap(lambda f: body_joints(flat, f))(phis))
half_x = np.ptp(b[:, J["r_shoulder"], 0]) / 2
b_lean = np.asarray(jax.vmap(lambda f: body_joints(p, f))(phis))
half_lean = np.ptp(b_lean[:, J["r_shoulder"], 0]) / 2
print(f"female shoulder x-excursion: {half_lean:.4f} with the lean, {half_x:.4f} without")
assert abs(half_x / table1_excursions(1.2, "female")["shoulder"]["x"] - 1) < 0.08
assert abs(half_lean - half_x) < 2e-4
for sex in ("male", "female"):
    t2 = table2_from_table1(sex)
    for part in ("shoulder", "hip"):
        for i, ax_ in enumerate("xy"):
            assert abs(t2[part][ax_] - TABLE2[sex][part][i]) < 0.01, (sex, part, ax_)
print("Table 2 reproduced from Table 1 through Formula (2)")

# %% [markdown]
# ## Table 4 — the nine patterns side by side
#
# Each designation `q-r` is a shoulder/hip size ratio `q` and a torsion ratio `r`.
# Front view (form), and the shoulder and hip lines seen from above at the moment of
# maximum yaw, magnified 3× (motion).

# %%
fig, ax = plt.subplots(figsize=(9, 11))
gp.plot_patterns(ax=ax)
plt.show()

# %%
assert len(PATTERNS) == 9
for name in PATTERNS:
    q_, r_ = (float(v) for v in name.split("-"))
    p = pattern(name)
    assert abs(float(p.shoulder_hip_ratio) - q_) < 1e-12
    assert abs(float(p.torsion_ratio) - r_) < 1e-12
    assert abs(float(p.cm) - q_ / (1 + q_)) < 1e-12
    print(f"{name:10s} {PATTERN_DESCRIPTIONS[name]:36s} Cm {100 * float(p.cm):.1f} %")

# %% [markdown]
# ## Figures 9–13 — the motion patterns on the five actor models
#
# "Figure 9. Pattern 1.04-1.00 on Actor Model 1" (point lights), "Figure 10. Motion
# Pattern 4.00 on Actor Model 2" (the male figure), "Figure 11. Motion Pattern 7.62 on
# Actor Model 3" (the flour sack), "Figure 12. Motion Pattern 0.13 on Actor Model 4" (the
# tea pot), "Figure 13. Motion Pattern 1.00 on Actor Model 5" (the broom), each shown at
# frames 8, 15, 22 and 29 of the 36-frame loop, seen by the thesis's observer at 45° to
# the right front.  7.62 and 0.13 are Table 2's 3.81 and 0.262 at +100 % exaggeration
# (`gaitfit.model.patterns.exaggerate`: the sex-typical rotation doubled); 4.00 is Table
# 4's name for Table 2's 3.81.  The conditions come from `gaitfit.stimuli.conditions`.

# %%
import os
from pathlib import Path

from gaitfit.stimuli import render_actor
from gaitfit.stimuli.conditions import condition_params

FIGS = [  # figure, actor, condition, level, the caption's number
    (9, "points", "androgynous", 0, 1.00),
    (10, "figure", "masculine_motion", 0, 4.00),
    (11, "sack", "masculine_motion", 100, 7.62),
    (12, "teapot", "feminine_motion", 100, 0.13),
    (13, "broom", "androgynous", 0, 1.00),
]
FRAMES = (8, 15, 22, 29)  # 1-based, as printed
times36 = np.arange(36) / 30.0
rows = []
for fig_no, actor, cond, level, caption in FIGS:
    wp = condition_params(cond, level)
    tr_ = float(wp.torsion_ratio)
    # the caption's number, to its printed precision (4.00 is Table 4's rounding of 3.81)
    assert abs(tr_ - caption) < (0.2 if fig_no == 10 else 0.01), (fig_no, tr_)
    frames = render_actor(wp, actor=actor, size=(240, 270), times=times36)
    assert np.array_equal(frames[0], frames[35])  # the loop closes
    rows.append(np.concatenate([frames[k - 1] for k in FRAMES], axis=1))
    print(f"Figure {fig_no}: {actor:7s} {cond:18s} +{level:3d} %  torsion ratio {tr_:.3f}")
grid = np.concatenate(rows, axis=0)

fig, ax = plt.subplots(figsize=(8, 11))
ax.imshow(grid, cmap="gray", vmin=0, vmax=255)
ax.set_xticks([120 + 240 * i for i in range(4)], [f"Frame {k}" for k in FRAMES])
ax.set_yticks([135 + 270 * i for i in range(5)],
              [f"Fig. {f[0]}\n{f[1]}" for f in FIGS])  # fmt: skip
plt.show()
if os.environ.get("GAITFIT_WRITE_DOCS"):  # scripts write docs/; test runs do not
    from skimage.io import imsave

    imsave(Path("..") / "docs" / "figures_9_13.png", grid, check_contrast=False)
