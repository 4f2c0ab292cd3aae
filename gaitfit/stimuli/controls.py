"""Control stimuli for point-light walkers (as in the BioMotion Toolbox and PLAViMoP).

Each control is a pure function of the dots' positions ``(T, N, 3)`` in the body world
frame (x forward, y up, z right; :func:`gaitfit.stimuli.rig.body_world_positions`) and
returns the new positions and a JSON-ready ``truth`` dict that says exactly what was done:

- :func:`scramble`: every dot keeps its own motion (its path about its mean position, and
  the walker's progression) but starts from a random place within the figure's box
  (the box of the mean posture), so the form is gone and the local motion stays;
- :func:`invert`: upside down, a mirror of the vertical about the figure's mid height
  (walking direction and left/right kept);
- :func:`mask`: ``n`` extra dots, each moving as one of the walker's own dots (chosen at
  random), displaced by a random offset within a box twice the figure's size.
"""

from __future__ import annotations

import numpy as np

from ..errors import GaitfitError

__all__ = ["CONTROLS", "scramble", "invert", "mask", "apply_control"]

CONTROLS: tuple[str, ...] = ("scrambled", "inverted", "masked")


def _check(points) -> np.ndarray:
    p = np.asarray(points, float)
    if p.ndim != 3 or p.shape[-1] != 3 or p.shape[0] < 1 or p.shape[1] < 1:
        raise GaitfitError(f"controls need dot positions (frames, dots, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise GaitfitError("controls need every dot in every frame; fill the gaps first")
    return p


def _progression(p: np.ndarray) -> np.ndarray:
    """``(T, 3)`` the walker's centre per frame (mean of the dots)."""
    return p.mean(axis=1)


def _box(p: np.ndarray):
    rel = p - _progression(p)[:, None]
    mean_pose = rel.mean(axis=0)
    return mean_pose.min(axis=0), mean_pose.max(axis=0)


def scramble(points, *, seed: int = 0) -> tuple[np.ndarray, dict]:
    """Scrambled walker: each dot's own motion from a random start in the figure's box."""
    p = _check(points)
    rng = np.random.default_rng(seed)
    c = _progression(p)
    rel = p - c[:, None]
    own = rel - rel.mean(axis=0, keepdims=True)  # each dot's motion about its mean place
    lo, hi = _box(p)
    starts = rng.uniform(lo, hi, size=(p.shape[1], 3))
    out = c[:, None] + starts[None] + own
    truth = {"control": "scrambled", "seed": int(seed), "box_min": lo.tolist(),
             "box_max": hi.tolist(), "mean_positions": starts.tolist()}  # fmt: skip
    return out, truth


def invert(points) -> tuple[np.ndarray, dict]:
    """Upside-down walker: ``y -> 2 y_mid - y`` about the figure's mid height."""
    p = _check(points)
    y_mid = 0.5 * (p[..., 1].min() + p[..., 1].max())
    out = p.copy()
    out[..., 1] = 2 * y_mid - p[..., 1]
    return out, {"control": "inverted", "mirror_y": float(y_mid)}


def mask(points, n_dots: int, *, seed: int = 0) -> tuple[np.ndarray, dict]:
    """The walker plus ``n_dots`` masking dots copied from its own dots at random offsets;
    the walker's dots come first."""
    p = _check(points)
    n = int(n_dots)
    if n < 1 or n != n_dots:
        raise GaitfitError(f"mask needs a whole number of extra dots >= 1, got {n_dots}")
    rng = np.random.default_rng(seed)
    lo, hi = _box(p)
    centre, half = 0.5 * (lo + hi), (hi - lo)  # a box twice the figure's size
    src = rng.integers(0, p.shape[1], size=n)
    rel = p - _progression(p)[:, None]
    target = rng.uniform(centre - half, centre + half, size=(n, 3))
    offsets = target - rel[:, src].mean(axis=0)
    extra = p[:, src] + offsets[None]
    truth = {"control": "masked", "seed": int(seed), "n_dots": n,
             "source_dots": src.tolist(), "offsets": offsets.tolist()}  # fmt: skip
    return np.concatenate([p, extra], axis=1), truth


def apply_control(points, control: str | None, *, seed: int = 0, mask_dots: int = 13):
    """Apply the named control (None: unchanged): ``(positions, truth)``."""
    if control is None:
        return _check(points), {"control": None}
    c = str(control).strip().lower()
    if c == "scrambled":
        return scramble(points, seed=seed)
    if c == "inverted":
        return invert(points)
    if c == "masked":
        return mask(points, mask_dots, seed=seed)
    raise GaitfitError(f"unknown control {control!r}; use one of {', '.join(CONTROLS)}")
