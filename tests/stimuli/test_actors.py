"""Actor models: skinning, the rasteriser against scikit-image, the teapot's torsion."""

from __future__ import annotations

import numpy as np
import pytest
from skimage.draw import polygon

from gaitfit.core.trajectory import JOINT_INDEX as J
from gaitfit.errors import GaitfitError
from gaitfit.model.camera import Camera
from gaitfit.model.patterns import pattern
from gaitfit.stimuli import mesh as M
from gaitfit.stimuli.actors import ACTORS, actor_vertices, render_actor
from gaitfit.stimuli.raster import rasterize, view_params
from gaitfit.stimuli.rig import BONE_INDEX, BONES, rig_from

TIMES = np.arange(36) / 30.0


@pytest.fixture(scope="module")
def rig():
    return rig_from(pattern("1.10-4.00", torso_length=480.0), times=TIMES)


def _rigid_transform(rig, bone, v_bind, origins):
    """Where one bone alone would put a bind-pose point, every frame (independent code)."""
    b = BONE_INDEX[bone]
    local = rig.torso * (v_bind - origins[b])
    return np.array([rig.R[t, b] @ local + rig.o[t, b] for t in range(rig.n_frames)])


@pytest.mark.parametrize("actor", ["figure", "sack", "teapot", "broom"])
def test_rigid_vertices_follow_their_bone_and_weighted_lie_between(rig, actor):
    mesh, world = actor_vertices(actor, rig)
    origins = M.bind_origins(rig.dims)
    rng = np.random.default_rng(1)
    w = mesh.weights
    rigid = np.nonzero((w == 1.0) | (mesh.bones[:, 0] == mesh.bones[:, 1]))[0]
    mixed = np.nonzero((w > 0.05) & (w < 0.95) & (mesh.bones[:, 0] != mesh.bones[:, 1]))[0]
    assert len(rigid) and len(mixed)
    for i in rng.choice(rigid, 20):
        ref = _rigid_transform(rig, BONES[mesh.bones[i, 0]], mesh.vertices[i], origins)
        np.testing.assert_allclose(world[:, i], ref, atol=1e-9)
    for i in rng.choice(mixed, 20):
        a = _rigid_transform(rig, BONES[mesh.bones[i, 0]], mesh.vertices[i], origins)
        b = _rigid_transform(rig, BONES[mesh.bones[i, 1]], mesh.vertices[i], origins)
        p = world[:, i]
        # on the segment between the two bones' transforms, at the weight's fraction
        np.testing.assert_allclose(np.linalg.norm(p - a, axis=1) + np.linalg.norm(p - b, axis=1),
                                   np.linalg.norm(a - b, axis=1), atol=1e-6)  # fmt: skip
        np.testing.assert_allclose(p, w[i] * a + (1 - w[i]) * b, atol=1e-9)


def test_figure_hands_and_feet_follow_the_joints(rig):
    # the forearm's end cap sits on the wrist, the shin's on the ankle, in every frame
    mesh, world = actor_vertices("figure", rig)
    origins = M.bind_origins(rig.dims)
    for joint, bone, seg in (("r_wrist", "r_ulna", "ulna"), ("l_ankle", "l_tibia", "tibia")):
        tip = origins[BONE_INDEX[bone]] - (0, rig.dims[seg], 0)
        k = int(np.argmin(np.linalg.norm(mesh.vertices - tip, axis=1)))
        assert np.linalg.norm(mesh.vertices[k] - tip) < 1e-9
        np.testing.assert_allclose(world[:, k], rig.joints[:, J[joint]], atol=1e-6)


def _yaw(v):
    """Angle (deg) of a horizontal vector from the lateral +z axis toward +x (forward)."""
    return np.degrees(np.arctan2(v[..., 0], v[..., 2]))


def test_teapot_body_rotates_as_the_shoulders_do():
    p = pattern("1.04-4.00")  # a 4:1 walker: the shoulders twist 4x the hips
    rig = rig_from(p, fps=60, cycles=1)
    mesh, world = actor_vertices("teapot", rig)
    v = mesh.vertices
    spout = np.argmax(v[:, 2])  # the spout tip (right)
    handle = np.argmin(v[:, 2])  # the far end of the handle (left)
    cm = rig.cm
    yaw_spout = _yaw(world[:, spout] - cm) - _yaw(v[spout])
    yaw_handle = _yaw(-(world[:, handle] - cm)) - _yaw(-v[handle])
    sy, hy = float(p.shoulder_rotation_deg[1]), float(p.hip_rotation_deg[1])
    # yaw amplitudes (half the peak-to-peak) of the two appendages are the walker's
    assert np.ptp(yaw_spout) / 2 == pytest.approx(sy, rel=0.06)
    assert np.ptp(yaw_handle) / 2 == pytest.approx(hy, rel=0.08)
    assert np.ptp(yaw_spout) > 3.5 * np.ptp(yaw_handle)


def test_rasterizer_coverage_matches_skimage_polygon():
    cam = Camera(azimuth_deg=0.0, scale=1.0, image_size=(97, 61))  # odd, non-square
    vp = view_params(cam)
    rng = np.random.default_rng(4)
    w, h = cam.image_size
    for _ in range(30):
        xy = rng.uniform([-5, -5], [w + 5, h + 5], size=(3, 2))
        # azimuth 0: image x = world x, image y = -world y about the centre
        verts = np.c_[xy[:, 0] - (w - 1) / 2, (h - 1) / 2 - xy[:, 1], np.zeros(3)]
        img = rasterize(vp, verts, np.array([[0, 1, 2]]), np.array([1.0]), np.zeros(3),
                        ambient=1.0).reshape(h, w)  # fmt: skip
        rr, cc = polygon(xy[:, 1], xy[:, 0], shape=(h, w))
        ref = np.zeros((h, w), bool)
        ref[rr, cc] = True
        got = img > 0
        # the two may differ only on pixels whose centre lies on / next to an edge
        diff = got ^ ref
        assert diff.sum() <= max(2, 0.03 * ref.sum()), (diff.sum(), ref.sum())


def test_zbuffer_nearest_wins_whatever_the_order():
    cam = Camera(azimuth_deg=0.0, scale=1.0, image_size=(40, 30))  # camera on +z
    vp = view_params(cam)
    near = np.array([[-10, -10, 5.0], [10, -10, 5.0], [0, 10, 5.0]])
    far = near * [1.5, 1.5, 0] + [0, 0, -5.0]
    verts = np.concatenate([near, far])
    for faces, alb in (([[0, 1, 2], [3, 4, 5]], [0.5, 1.0]), ([[3, 4, 5], [0, 1, 2]], [1.0, 0.5])):
        img = rasterize(vp, verts, np.array(faces), np.array(alb), np.zeros(3),
                        ambient=1.0).reshape(30, 40)  # fmt: skip
        assert img[15, 20] == pytest.approx(0.5)  # the near triangle's albedo
        assert img[2, 20] == pytest.approx(1.0) or img[26, 5] == pytest.approx(1.0)


@pytest.mark.parametrize("actor", ACTORS)
def test_every_actor_visible_moving_and_looping(actor):
    fr = render_actor(pattern("1.10-4.00"), actor=actor, size=(80, 60), times=TIMES)
    assert fr.shape == (36, 60, 80) and fr.dtype == np.uint8
    assert all((f > 0).sum() > 15 for f in fr)  # a visible actor in every frame
    assert np.abs(fr[0].astype(int) - fr[17]).sum() > 0  # it moves
    np.testing.assert_array_equal(fr[0], fr[35])  # frame 36 equals frame 1


def test_render_actor_errors():
    p = pattern("1.10-4.00")
    with pytest.raises(GaitfitError, match="unknown actor"):
        render_actor(p, actor="cat", size=(32, 32), times=TIMES[:3])
    with pytest.raises(GaitfitError, match="3D"):
        render_actor(np.zeros((5, 13, 2)), actor="figure")
    bad = np.full((5, 13, 3), np.nan)
    with pytest.raises(GaitfitError, match="every joint"):
        render_actor(bad, actor="figure")
    with pytest.raises(GaitfitError, match="point lights"):
        render_actor(p, actor="teapot", control="scrambled", times=TIMES[:3])


def test_any_orientation_and_units_renders_the_same():
    # a mocap-like trajectory: mm, z up, walking along -y; the figure looks the same
    p = pattern("0.98-0.25")
    from gaitfit.model.walker import synthesize

    tr = synthesize(p, times=TIMES)
    rot = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])  # x->-y, y->z, z->-x
    assert np.linalg.det(rot) == pytest.approx(1.0)
    mocap = 1000.0 * tr.positions @ rot.T + [5.0, 7.0, 900.0]
    a = render_actor(tr.positions, actor="figure", size=(80, 60))
    b = render_actor(mocap, actor="figure", size=(80, 60))
    assert np.mean(a != b) < 0.01
