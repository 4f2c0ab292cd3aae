"""gaitfit.plot: every function returns its Axes, draws something, and writes files.

No fit is run here (that is slow); plots of fits use a FitResult built from the synthesized
truth plus known noise, so the residual plot can be checked against that noise.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from gaitfit import plot as gp  # noqa: E402
from gaitfit.errors import GaitfitError  # noqa: E402
from gaitfit.fitting import FitResult  # noqa: E402
from gaitfit.model.patterns import PATTERNS, pattern  # noqa: E402
from gaitfit.model.walker import synthesize  # noqa: E402

NOISE_MM = 5.0


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def walk():
    """A 3D walker in mm, rotated arbitrarily (y is not up), and a fake fit of it."""
    p = pattern("1.10-4.00")
    traj = synthesize(p, fps=30, cycles=1.5)
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    obs = traj.with_positions(traj.positions @ q.T * 500.0, units="mm")
    pred = np.asarray(obs.positions) + rng.normal(scale=NOISE_MM, size=obs.positions.shape)
    fr = FitResult(
        params=p,
        indices={},
        covariance=np.eye(1),
        rms_residual=float(NOISE_MM * np.sqrt(3)),
        units="mm",
        frames=obs.n_frames,
        iterations=1,
        converged=True,
        predicted=pred,
    )
    return traj, obs, fr


def _entry(v, s):
    return {"value": v, "stderr": s}


def _result(name="a.csv", cm=0.523, tr=3.7):
    return {
        "input": name,
        "cm": _entry(cm, 0.004 if cm is not None else None),
        "torsion_ratio": _entry(tr, 0.4 if tr is not None else None),
        "shoulder_hip_ratio": _entry(1.1, 0.01),
        "period_s": _entry(1.17, 0.01),
        "cutting_torsion_deg": _entry(12.0, None),
        "shoulder_rotation_deg": {
            a: _entry(v, 0.1) for a, v in zip("xyz", (1.3, 6.5, 2.0), strict=False)
        },
        "hip_rotation_deg": {
            a: _entry(v, 0.1) for a, v in zip("xyz", (0.4, 1.6, 4.0), strict=False)
        },
        "fit": {"converged": True, "rms_residual": 1.2, "units": "mm", "frames": 52},
        "warnings": [],
    }


def test_side_view_recovers_forward_and_up(walk):
    """The side view of the rotated data equals the model's own (x forward, y up) up to a
    constant offset: the basis is found from the data alone (within 1 deg: 1.5 cycles
    bias the mean head direction slightly; 0.02 torso over a 2.5-torso body)."""
    traj, obs, _ = walk
    q = gp.side_view(obs) / 500.0
    ref = np.asarray(traj.positions)[..., :2]
    d = q - ref
    assert np.abs(d - d.reshape(-1, 2).mean(0)).max() < 0.02


def test_plot_trajectory_returns_axes_and_draws(walk):
    _, obs, _ = walk
    ax = gp.plot_trajectory(obs, figure_at=[0, 10])
    assert isinstance(ax, Axes)
    assert len(ax.lines) >= 13  # one path per joint, plus the sticks
    _, ax2 = plt.subplots()
    assert gp.plot_trajectory(obs, relative=True, joints=["r_ankle"], ax=ax2) is ax2
    with pytest.raises(GaitfitError, match="unknown joint"):
        gp.plot_trajectory(obs, joints=["tail"])


def test_plot_trajectory_image_coordinates_flip_y(walk):
    """2D image data (y down) are drawn with the head above the ankles."""
    from gaitfit import Trajectory

    traj, _, _ = walk
    img = np.asarray(traj.positions)[..., :2] * [100.0, -100.0] + [320.0, 240.0]
    t2 = Trajectory.from_array(img, fps=30, units="px", coords="image")
    q = gp.side_view(t2)
    assert np.all(q[:, 0, 1] > q[:, 11, 1])  # head above r_ankle
    assert isinstance(gp.plot_trajectory(t2), Axes)


def test_plot_fit_and_residuals(walk):
    _, obs, fr = walk
    ax = gp.plot_fit(obs, fr)
    assert isinstance(ax, Axes)
    assert len(ax.get_yticklabels()) == 13
    assert isinstance(gp.plot_fit(obs, fr, coord="up", joints=["r_ankle", "l_ankle"]), Axes)
    ax = gp.plot_residuals(obs, fr)
    heights = np.array([b.get_height() for b in ax.patches])
    # per-joint RMS distance of isotropic 3D noise of SD 5 mm is 5*sqrt(3) = 8.66 mm
    assert heights.shape == (13,)
    assert np.allclose(heights, NOISE_MM * np.sqrt(3), rtol=0.2)
    assert isinstance(gp.plot_residuals(obs, fr, kind="time"), Axes)
    with pytest.raises(GaitfitError):
        gp.plot_residuals(obs, fr, kind="bogus")


def test_plot_fit_rejects_dimension_mismatch(walk):
    traj, obs, fr = walk
    from gaitfit import Trajectory

    t2 = Trajectory.from_array(np.asarray(traj.positions)[..., :2], fps=30)
    with pytest.raises(GaitfitError, match="2D"):
        gp.plot_fit(t2, fr)


def test_thesis_figures_return_axes():
    for fn in (
        gp.plot_excursion_ellipses,
        gp.plot_shoulder_hip_movement,
        gp.plot_center_of_moment,
        gp.plot_patterns,
    ):
        ax = fn()
        assert isinstance(ax, Axes), fn.__name__
        assert ax.lines, fn.__name__
    ax = gp.plot_patterns()
    texts = " ".join(t.get_text() for t in ax.texts)
    assert all(name in texts for name in PATTERNS)
    assert isinstance(gp.plot_excursion_ellipses(pattern("0.98-0.25"), table1=False), Axes)


def test_plot_scales_marks_and_not_identifiable():
    res = [_result(), _result("b.csv", cm=0.49, tr=None)]
    ax = gp.plot_scales(res, truth=[{"cm": 0.524, "torsion_ratio": 4.0}, None])
    texts = [t.get_text() for t in ax.texts]
    for mark in ("1:4", "1:1", "4:1", "49 %", "52 %"):
        assert mark in texts
    assert any("b.csv: not identifiable" in t for t in texts)
    assert not any("a.csv: not identifiable" in t for t in texts)
    # a value far outside the range widens it and still draws
    assert isinstance(gp.plot_scales(_result(tr=30.0, cm=0.65)), Axes)


def _form_rows(ax) -> dict[str, float]:
    """Form-row title -> its y (the text sits 0.3 above the row)."""
    return {t.get_text(): t.get_position()[1] - 0.3 for t in ax.texts
            if t.get_text().startswith("form:")}  # fmt: skip


def test_plot_scales_labels_which_cm_and_keeps_anchors_to_body_widths():
    """A body-width Cm is drawn against 49 %/52 %; a joint-centre Cm (mocap: 0.65) gets
    no such anchors, on its own labelled row; the kind comes from ``cm_widths`` or, in
    results without the key, from the value."""
    body = _result("thesis.csv", cm=0.523)
    joint = _result("mocap.bvh", cm=0.65) | {"cm_widths": "joint-centre"}
    old_joint = _result("old.bvh", cm=0.66)  # written before cm_widths existed
    for res, kinds in (([body], {"body"}), ([joint], {"joint"}), ([old_joint], {"joint"}),
                       ([body, joint], {"body", "joint"})):  # fmt: skip
        ax = gp.plot_scales(res)
        texts = [t.get_text() for t in ax.texts]
        rows = _form_rows(ax)
        assert {("joint" if "joint-centre" in r else "body") for r in rows} == kinds, rows
        assert ("49 %" in texts and "52 %" in texts) == ("body" in kinds), texts
        assert any("CMU" in t for t in texts) == ("joint" in kinds)
        # every walker's Cm marker sits on the row of its own kind
        ys = {ln.get_label(): ln.get_ydata()[0] for ln in ax.lines
              if not ln.get_label().startswith("_")}  # fmt: skip
        for r in res:
            k = "joint-centre" if r["cm"]["value"] > 0.6 else "body widths"
            row_y = next(y for title, y in rows.items() if k in title)
            assert abs(ys[r["input"]] - row_y) < 0.2, (r["input"], ys, rows)
        plt.close("all")
    fig = gp.result_figure([body, joint])
    table = " ".join(t.get_text() for a in fig.axes for t in a.texts)
    assert "(body widths)" in table and "(joint-centre widths)" in table


def test_save_result_plot_writes_png(tmp_path):
    out = tmp_path / "sub" / "summary.png"
    res = [_result(), _result("b.csv", tr=None), {"input": "c.csv", "error": "c.csv: no such file"}]
    assert gp.save_result_plot(res, out) == out
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 10_000
    assert [p.name for p in out.parent.iterdir()] == ["summary.png"]  # no temp files left


def test_save_result_plot_errors(tmp_path):
    with pytest.raises(GaitfitError, match=r"\.png"):
        gp.save_result_plot([_result()], tmp_path / "x.bmpx")
    with pytest.raises(GaitfitError, match="no such file"):
        gp.save_result_plot(
            [{"input": "c.csv", "error": "c.csv: no such file"}], tmp_path / "y.png"
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix,magic", [(".gif", b"GIF8"), (".mp4", b"ftyp")])
def test_animate_fit_writes_file(walk, tmp_path, suffix, magic):
    _, obs, fr = walk
    out = tmp_path / f"anim{suffix}"
    assert gp.animate_fit(obs, fr, out, max_frames=12) == out
    head = out.read_bytes()[:16]
    assert magic in head
    if suffix == ".gif":
        from PIL import Image

        with Image.open(out) as im:
            assert im.n_frames == 12
    with pytest.raises(GaitfitError, match="gif"):
        gp.animate_fit(obs, fr, tmp_path / "anim.avi")
