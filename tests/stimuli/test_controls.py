"""Scrambled, inverted and masked point-light controls."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit.errors import GaitfitError
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.stimuli.controls import apply_control, invert, mask, scramble


@pytest.fixture(scope="module")
def dots():
    return synthesize(pattern("1.10-4.00"), fps=30, cycles=2).positions


def test_scramble_keeps_each_dots_motion_and_moves_its_start(dots):
    out, truth = scramble(dots, seed=3)
    # each dot keeps its own motion, progression included: it is only displaced
    shift = out - dots
    np.testing.assert_allclose(shift - shift[0], 0.0, atol=1e-12)
    c0 = dots.mean(1, keepdims=True)
    starts = np.asarray(truth["mean_positions"])
    lo, hi = np.asarray(truth["box_min"]), np.asarray(truth["box_max"])
    assert np.all((starts >= lo) & (starts <= hi))
    # the form is gone: the mean posture differs from the walker's by far more than noise
    rel0 = (dots - c0).mean(0)
    assert np.linalg.norm(starts - rel0, axis=1).mean() > 0.2
    # reproducible by seed
    np.testing.assert_array_equal(scramble(dots, seed=3)[0], out)
    assert not np.allclose(scramble(dots, seed=4)[0], out)


def test_invert_is_upside_down_and_an_involution(dots):
    out, truth = invert(dots)
    y = truth["mirror_y"]
    np.testing.assert_allclose(out[..., 1], 2 * y - dots[..., 1])
    np.testing.assert_array_equal(out[..., [0, 2]], dots[..., [0, 2]])
    head, ankle = 0, 11
    assert np.all(out[:, head, 1] < out[:, ankle, 1])  # the head is now below the feet
    np.testing.assert_allclose(invert(out)[0], dots, atol=1e-12)


def test_mask_dots_copy_the_walkers_own_motion(dots):
    out, truth = mask(dots, 20, seed=1)
    assert out.shape == (dots.shape[0], 33, 3)
    np.testing.assert_array_equal(out[:, :13], dots)
    src = np.asarray(truth["source_dots"])
    off = np.asarray(truth["offsets"])
    np.testing.assert_allclose(out[:, 13:], dots[:, src] + off, atol=1e-12)
    # each extra dot moves exactly as its source: displacement between frames equal
    np.testing.assert_allclose(np.diff(out[:, 13:], axis=0), np.diff(dots[:, src], axis=0),
                               atol=1e-12)  # fmt: skip
    with pytest.raises(GaitfitError, match="whole number"):
        mask(dots, 0)
    with pytest.raises(GaitfitError, match="unknown control"):
        apply_control(dots, "wobbly")
