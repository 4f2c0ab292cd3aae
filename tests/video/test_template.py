"""The tracker's template (package data) is the model's default walker."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from gaitfit.core.params import WalkerParams
from gaitfit.core.trajectory import JOINTS
from gaitfit.video.template import MIRROR, template2d, template3d, template_coefficients

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "make_track_template.py"


def _script():
    spec = importlib.util.spec_from_file_location("_make_track_template", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_regenerated_template_equals_shipped():
    """scripts/make_track_template.py run now gives exactly the shipped coefficients."""
    regen = _script().template_coefficients()
    shipped = template_coefficients()
    assert shipped.shape == regen.shape == (17, 13, 3)
    np.testing.assert_array_equal(shipped, regen)


CMU = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "external" / "cmu-mocap"
if not CMU.is_dir():  # a worktree beside the main checkout
    CMU = Path("/work/shared/data/external/cmu-mocap")


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
def test_real_template_is_the_cmu_walks():
    """The shipped real template is the mean cycle of the CMU walks (regenerated here),
    and a real walk: legs longer and hips narrower than Table 3's walker, the right
    ankle ahead at phase 0 (right foot forward) as in the model."""
    real = _script().real_coefficients(data=CMU)
    np.testing.assert_array_equal(template_coefficients("real"), real)
    t, m = template3d("real"), template3d()
    J = {j: i for i, j in enumerate(JOINTS)}
    hips = lambda a: np.abs(a[:, J["r_hip"], 2] - a[:, J["l_hip"], 2]).mean()  # noqa: E731
    assert hips(t) < 0.8 * hips(m)
    assert t[:, J["r_ankle"], 1].mean() < m[:, J["r_ankle"], 1].mean()
    assert t[0, J["r_ankle"], 0] > t[0, J["l_ankle"], 0]
    with pytest.raises(ValueError, match="kind"):
        template_coefficients("cartoon")


def test_template_is_the_model_walker():
    """The numpy template (no JAX at track time) against the model's joints (JAX)."""
    import jax

    from gaitfit.model.walker import body_joints

    phis = np.arange(0, 360, 7) / 360.0
    ref = np.asarray(jax.vmap(lambda f: body_joints(WalkerParams(), f))(phis))
    np.testing.assert_allclose(template3d()[::7], ref, atol=1e-5)  # torso units


def test_template2d_and_mirror():
    t3 = template3d()
    side = template2d(0.0)  # from the walker's right: x = forward, y = -up
    np.testing.assert_allclose(side[..., 0], t3[..., 0], atol=1e-12)
    np.testing.assert_allclose(side[..., 1], -t3[..., 1], atol=1e-12)
    front = template2d(90.0)  # from the front: image x = the walker's left (-z)
    np.testing.assert_allclose(front[..., 0], -t3[..., 2], atol=1e-12)
    assert np.array_equal(MIRROR[MIRROR], np.arange(13)) and MIRROR[0] == 0
