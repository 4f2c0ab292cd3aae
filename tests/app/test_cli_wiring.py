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


def _analyze(capfd, args) -> dict:
    capfd.readouterr()
    rc = main(["analyze", *map(str, args), "--json", "-"])
    cap = capfd.readouterr()
    assert rc == 0, cap.err
    assert cap.err == ""
    return json.loads(cap.out)


def test_analyze_gives_the_direct_estimate_beside_the_fit_for_3d(capfd):
    res = _analyze(capfd, [WALKER])
    d = res["direct"]
    assert d["method"] == "direct"
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
        assert set(d[k]) == {"value", "stderr"}
    # a thesis walker: both read back its own torsion ratio 4 (Table 4's 1.10-4.00)
    assert d["torsion_ratio"]["value"] == pytest.approx(4.0, rel=1e-3)
    assert res["torsion_ratio"]["value"] == pytest.approx(4.0, rel=1e-2)
    assert not any("disagree" in w for w in res["warnings"])


def test_analyze_of_a_video_has_no_direct_block(capfd):
    res = _analyze(capfd, [REPO / "data" / "synthetic" / "videos" / "1.10-4.00_az45.mkv"])
    assert "direct" not in res and -180 < res["fit"]["azimuth_deg"] <= 180


def test_custom_marker_mapping_from_the_command_line(tmp_path, capfd):
    """A TRC whose markers no built-in set knows: refused with what to do, then fitted
    with --map, to the same numbers as the same walker with canonical names."""
    canon = tmp_path / "walker.trc"
    assert main(["synth", "--pattern", "1.10-4.00", "--cycles", "3", "--out", str(canon)]) == 0
    lines = canon.read_text().splitlines(keepends=True)
    names = lines[3].rstrip("\n").split("\t")
    mapping = {}
    for i, n in enumerate(names):
        if n and n not in ("Frame#", "Time"):
            mapping[n] = f"Dot{len(mapping) + 1:02d}"
            names[i] = mapping[n]
    odd = tmp_path / "odd.trc"
    odd.write_text("".join(lines[:3]) + "\t".join(names) + "\n" + "".join(lines[4:]))
    capfd.readouterr()
    assert main(["analyze", str(odd), "--json", "-"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--map FILE.json" in err[0]
    m = tmp_path / "map.json"
    m.write_text(json.dumps(mapping))
    got = _analyze(capfd, [odd, "--map", m])
    want = _analyze(capfd, [canon])
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        assert got[k]["value"] == pytest.approx(want[k]["value"], rel=1e-9), k
