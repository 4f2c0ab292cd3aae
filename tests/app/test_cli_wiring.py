"""The command line reaches the stimuli, actor, control, scale and facing options.

Each case runs ``gaitfit.app.cli.main`` in-process and checks the written file by reading it
back (frames decoded with OpenCV, dots detected), so a silently ignored option fails.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from gaitfit import JOINTS
from gaitfit.app.cli import main
from gaitfit.io import read_trajectory
from gaitfit.video.detect import detect

REPO = Path(__file__).resolve().parents[2]
EXTERNAL = REPO.parent / "shared" / "data" / "external"
WALKER = REPO / "data" / "synthetic" / "1.10-4.00.csv"


def _frames(path) -> np.ndarray:
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f[..., 0] if f.ndim == 3 else f)
    cap.release()
    return np.asarray(out)


def test_stimuli_command_writes_the_condition_set(tmp_path, capfd):
    out = tmp_path / "set"
    assert main(["stimuli", "--out", str(out), "--levels", "0,100", "--size", "96x72"]) == 0
    rows = list(csv.DictReader((out / "manifest.csv").open()))
    # 5 point-light conditions and 4 x (androgynous, masculine, feminine) per level
    assert len(rows) == 2 * (5 + 4 * 3) - (1 + 4)  # the androgynous ones exist at 0 % only
    fig = [r for r in rows if r["actor"] == "points" and r["condition"] == "masculine_motion"]
    assert {r["level"] for r in fig} == {"0", "100"}
    top = next(r for r in fig if r["level"] == "100")
    assert float(top["torsion_ratio"]) == pytest.approx(7.62, rel=5e-3)  # Figure 11
    v = _frames(out / top["file"])
    assert v.shape[0] == 36 and v.shape[1:] == (72, 96)
    assert np.array_equal(v[0], v[-1])  # frame 36 equals frame 1
    truth = json.loads((out / top["file"]).with_suffix(".truth.json").read_text())
    assert truth["torsion_ratio"] == pytest.approx(float(top["torsion_ratio"]), rel=1e-4)
    # a second run resumes: nothing is rewritten
    mtime = (out / top["file"]).stat().st_mtime_ns
    assert main(["stimuli", "--out", str(out), "--levels", "0,100", "--size", "96x72"]) == 0
    assert (out / top["file"]).stat().st_mtime_ns == mtime


@pytest.mark.parametrize("extra", [["--actor", "teapot"], ["--actor", "figure"], ["--invert"]])
def test_render_actor_and_controls(tmp_path, extra):
    out = tmp_path / "a.mkv"
    assert main(["render", str(WALKER), "--size", "160x120", "--out", str(out), *extra]) == 0
    v = _frames(out).astype(float)
    assert v.shape[1:] == (120, 160)
    assert (v[0] > 20).sum() > 30, "nothing visible"
    assert np.abs(v[0] - v[len(v) // 2]).sum() > 0, "the actor does not move"
    assert out.with_suffix(".truth.json").exists()


def test_render_scale_option_changes_the_size_on_screen(tmp_path):
    spans = []
    for scale in (None, "0.08"):  # the CSV is in mm: the default is 100 px / 500 mm torso
        out = tmp_path / f"s{scale}.mkv"
        extra = [] if scale is None else ["--scale", scale]
        assert main(["render", str(WALKER), "--out", str(out), *extra]) == 0
        xy = detect(_frames(out)[0])
        spans.append(np.ptp(xy[:, 1]))
    assert spans[1] == pytest.approx(0.4 * spans[0], rel=0.05)  # torso units: 100 px default


def test_render_real_mocap_shows_the_walker(tmp_path):
    c3d = EXTERNAL / "cmu-mocap" / "02_01.c3d"
    if not c3d.exists():
        pytest.skip(f"{c3d} not checked out")
    out = tmp_path / "c.mkv"
    assert main(["render", str(c3d), "--azimuth", "45", "--out", str(out)]) == 0
    assert len(detect(_frames(out)[10])) == 13


def test_map_on_a_non_marker_file_is_a_clear_error(tmp_path, capfd):
    m = tmp_path / "m.json"
    m.write_text('{"head": "HEAD"}')
    rc = main(["render", str(WALKER), "--map", str(m), "--out", str(tmp_path / "x.mkv")])
    err = capfd.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--map applies to marker files" in err[0]
    assert not (tmp_path / "x.mkv").exists()


def test_track_facing_option_mirrors_an_unoccluded_video(tmp_path):
    video = tmp_path / "v.mkv"
    assert main(["render", str(WALKER), "--azimuth", "45", "--out", str(video)]) == 0
    res = {}
    for facing in ("toward", "away"):
        out = tmp_path / f"{facing}.csv"
        assert main(["track", str(video), "--facing", facing, "--out", str(out)]) == 0
        res[facing] = read_trajectory(out).canonical().positions
    # the same dots, the walker's sides swapped: r_ankle of one is l_ankle of the other
    a, b = res["toward"], res["away"]
    ra, la = JOINTS.index("r_ankle"), JOINTS.index("l_ankle")
    assert np.nanmax(np.abs(a[:, ra] - b[:, la])) < 1e-6
    assert np.nanmax(np.abs(a[:, ra] - a[:, la])) > 5.0
