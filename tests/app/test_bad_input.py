"""The bad-input matrix: every CLI command and every reader over broken inputs.

The error contract of DESIGN.md: a non-zero exit, exactly one stderr line beginning
``gaitfit: error:`` (and not an "internal error": bad input must be recognised as such),
no traceback, no output file (not even a temporary one) left in the output folder, and
no hang.  Most cases call ``gaitfit.app.cli.main`` in-process (JAX compiles once); a few run
``python -m gaitfit`` to prove that nothing escapes the real entry point.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gaitfit import io
from gaitfit.app.cli import main
from gaitfit.core.trajectory import JOINTS, Trajectory

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
CMU = DATA / "cmu-mocap"
KINECT = DATA / "kinectgait" / "Person002_walk1.txt"
HANG_S = 120  # no single in-process case may take longer than this

pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    """The session's shared XLA cache (same folder as tests/test_batch.py)."""
    d = tmp_path_factory.getbasetemp() / "jax-cache"
    d.mkdir(exist_ok=True)
    old = os.environ.get("GAITFIT_CACHE_DIR")
    os.environ["GAITFIT_CACHE_DIR"] = str(d)
    yield
    if old is None:
        os.environ.pop("GAITFIT_CACHE_DIR", None)
    else:
        os.environ["GAITFIT_CACHE_DIR"] = old


@pytest.fixture(scope="module")
def src(tmp_path_factory):
    """Valid inputs of every kind to break: trajectories, mocap files and a video."""
    d = tmp_path_factory.mktemp("src")
    for sfx in (".csv", ".npz", ".c3d", ".trc"):
        out = d / f"walker{sfx}"
        args = ["synth", "--pattern", "1.10-4.00", "--cycles", "2", "--out", str(out)]
        assert main(args) == 0
    files = {sfx: d / f"walker{sfx}" for sfx in (".csv", ".npz", ".c3d", ".trc")}
    if DATA.is_dir():
        files[".bvh"] = CMU / "131_01.bvh"
        files[".amc"] = CMU / "35_01.amc"
        files[".txt"] = KINECT
    args = ["render", str(files[".csv"]), "--size", "240x180", "--out", str(d / "walker.avi")]
    assert main(args) == 0
    files[".avi"] = d / "walker.avi"
    return files


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def check_error(capfd, argv, folder: Path, *, allow_ok=False):
    """Run ``main(argv)``; assert the error contract (or, with allow_ok, a clean success)."""
    before = _listing(folder)
    capfd.readouterr()
    t0 = time.monotonic()
    rc = main([str(a) for a in argv])
    elapsed = time.monotonic() - t0
    cap = capfd.readouterr()
    assert elapsed < HANG_S, f"{argv}: took {elapsed:.0f} s"
    assert "Traceback" not in cap.err + cap.out, cap.err
    new = _listing(folder) - before
    if allow_ok and rc == 0:
        assert cap.err.strip() == "", cap.err
        assert not [n for n in new if ".part" in n], new  # no temporary left behind
        return rc, cap
    err = cap.err.strip().splitlines()
    assert rc != 0, f"{argv}: exit 0 for bad input\n{cap.out[-500:]}"
    assert len(err) == 1 and err[0].startswith("gaitfit: error:"), cap.err
    assert "internal error" not in err[0], err[0]
    assert not new, f"{argv}: left {sorted(new)}"
    return rc, cap


# ---- files made bad ------------------------------------------------------------------------
def _corrupt(data: bytes, seed=0) -> bytes:
    b = bytearray(data)
    rng = np.random.default_rng(seed)
    hi = min(len(b), 4096)
    for i in rng.integers(0, hi, size=max(8, hi // 50)):
        b[i] = int(rng.integers(0, 256))
    return bytes(b)


_PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4
_KINDS = {
    "empty": lambda b: b"",
    "truncated": lambda b: b[: max(1, len(b) // 3)],
    "corrupted": _corrupt,
    "wrong-format": lambda b: _PNG,
}
_READERS = [".csv", ".npz", ".c3d", ".trc", ".bvh", ".amc", ".txt", ".avi"]


_READER_CASES = [(sfx, kind) for sfx in _READERS for kind in _KINDS]


@pytest.mark.parametrize("sfx,kind", _READER_CASES)
def test_reader_matrix(tmp_path, capfd, src, sfx, kind):
    """analyze over empty / truncated / corrupted / wrong-format files of each reader."""
    if sfx not in src:
        pytest.skip(f"real {sfx} data not checked out")
    bad = tmp_path / "in" / f"bad{sfx}"
    bad.parent.mkdir()
    bad.write_bytes(_KINDS[kind](src[sfx].read_bytes()))
    extra = ["--asf", CMU / "35.asf"] if sfx == ".amc" else []
    out = tmp_path / "out"
    out.mkdir()
    # a truncated or corrupted text file may still hold a fittable walker: then it must
    # succeed cleanly; empty and wrong-format files never do
    ok = kind in ("truncated", "corrupted")
    rc, cap = check_error(capfd, ["analyze", bad, *extra, "--json", "-"], out, allow_ok=ok)
    if rc == 0:  # a fitted result: Cm, or a warning that says why it is withheld
        res = json.loads(cap.out)
        cm = res["cm"]["value"]
        assert (cm is not None and np.isfinite(cm)) or res["warnings"], res["warnings"]


# ---- data that cannot support a fit ----------------------------------------------------------
def _walker(src) -> tuple[np.ndarray, float]:
    tr = io.read_trajectory(src[".csv"])
    return np.array(tr.positions), float(tr.fps)


def _write_csv(path: Path, pos: np.ndarray, fps=30.0, header=None) -> Path:
    cols = ["time"] + [f"{j}_{a}" for j in JOINTS for a in "xyz"[: pos.shape[-1]]]
    header = header or ",".join(cols)
    t = np.arange(len(pos)) / fps
    rows = np.column_stack([t, pos.reshape(len(pos), -1)])
    lines = [",".join("" if np.isnan(v) else repr(float(v)) for v in r) for r in rows]
    path.write_text(header + "\n" + "\n".join(lines) + "\n")
    return path


def _data_case(name, pos, fps):
    p = pos.copy()
    if name == "all-nan":
        p[:] = np.nan
    elif name == "inf":
        p[::7, 3] = np.inf
    elif name == "nan-text":
        return None  # written specially below
    elif name == "short":
        p = p[: int(0.3 * len(p) / 2)]  # 0.3 of a gait cycle
    elif name == "still":
        p[:] = p[0]
    elif name == "joint-missing":
        p[:, JOINTS.index("l_wrist")] = np.nan
    elif name == "three-frames":
        p = p[:3]
    return p


@pytest.mark.parametrize(
    "name,must_fail",
    [
        ("all-nan", True),
        ("inf", False),
        ("nan-text", False),
        ("short", True),
        ("still", True),
        ("three-frames", True),
        ("joint-missing", False),
    ],
)
def test_data_that_cannot_be_fitted(tmp_path, capfd, src, name, must_fail):
    pos, fps = _walker(src)
    f = tmp_path / f"{name}.csv"
    if name == "nan-text":
        _write_csv(f, pos, fps)
        lines = f.read_text().splitlines()
        lines[5] = ",".join(["nan"] * len(lines[5].split(",")))
        lines[9] = lines[9].replace(lines[9].split(",")[4], "inf", 1)
        f.write_text("\n".join(lines) + "\n")
    else:
        _write_csv(f, _data_case(name, pos, fps), fps)
    out = tmp_path / "out"
    out.mkdir()
    rc, cap = check_error(capfd, ["analyze", f, "--json", "-"], out, allow_ok=not must_fail)
    if rc == 0:
        res = json.loads(cap.out)
        assert np.isfinite(res["cm"]["value"])
        if name == "joint-missing":
            assert res["fit"]["converged"]


@pytest.mark.parametrize(
    "header",
    [
        "time,foo_x,foo_y,foo_z",  # unknown joints
        "frame,{rest}",  # no time column
        "time,{rest},extra_x",  # an extra unknown column
        "time,{rest_2d}",  # 2D header over 3D rows
    ],
)
def test_wrong_columns(tmp_path, capfd, src, header):
    pos, fps = _walker(src)
    rest = ",".join(f"{j}_{a}" for j in JOINTS for a in "xyz")
    rest_2d = ",".join(f"{j}_{a}" for j in JOINTS for a in "xy")
    f = _write_csv(tmp_path / "w.csv", pos, fps, header=header.format(rest=rest, rest_2d=rest_2d))
    out = tmp_path / "out"
    out.mkdir()
    check_error(capfd, ["analyze", f, "--json", "-"], out)


@pytest.fixture(scope="module")
def long_npz(src, tmp_path_factory):
    """100k frames (55 min at 30 fps) of a steady walker: the 2-cycle clip tiled."""
    tr = io.read_trajectory(src[".npz"])
    pos = np.array(tr.positions)
    reps = int(np.ceil(100_000 / len(pos)))
    # each repetition moves on by the clip's travel plus one frame's
    step = pos[-1].mean(0) - pos[0].mean(0) + (pos[1].mean(0) - pos[0].mean(0))
    long = np.concatenate([pos + k * step for k in range(reps)])[:100_000]
    f = tmp_path_factory.mktemp("long") / "long.npz"
    io.write_trajectory(f, Trajectory.from_array(long, fps=tr.fps, units=tr.units))
    return f


@pytest.mark.timeout(300)
def test_very_long_recording_is_fitted_without_hanging(tmp_path, capfd, long_npz):
    """The fitter subsamples long recordings: it finishes quickly (the timeout), within
    the error contract, fits at most 2048 frames, says so, and gets the walker right.
    (One analyze for both checks: the two tests that ran it twice cost ~20 s more.)"""
    out = tmp_path / "out"
    out.mkdir()
    rc, cap = check_error(capfd, ["analyze", long_npz, "--json", "-"], out, allow_ok=True)
    assert rc == 0
    res = json.loads(cap.out)
    assert res["fit"]["frames"] <= 2048
    assert abs(res["torsion_ratio"]["value"] - 4.0) < 0.1
    assert any("long recording" in w for w in res["warnings"]), res["warnings"]


# ---- every command ---------------------------------------------------------------------------
# {w}: a good 3D walker CSV, {avi}: a good video, {d}: the inputs folder, {o}: the output
# folder (fresh for each case).  Each case must end with the error contract.
CASES = [
    ("synth bad pattern", "synth --pattern walk-fast --out {o}/s.csv"),
    ("synth zero cycles", "synth --pattern 1.10-4.00 --cycles 0 --out {o}/s.csv"),
    ("synth nan cycles", "synth --pattern 1.10-4.00 --cycles nan --out {o}/s.csv"),
    ("synth negative fps", "synth --pattern 1.10-4.00 --fps -30 --out {o}/s.csv"),
    ("synth bad suffix", "synth --pattern 1.10-4.00 --out {o}/s.json"),
    ("synth no --out", "synth --pattern 1.10-4.00"),
    ("render empty", "render {d}/empty.csv --out {o}/v.avi"),
    ("render missing", "render {d}/missing.csv --out {o}/v.avi"),
    ("render 2D input", "render {d}/tracks2d.csv --out {o}/v.avi"),
    ("render bad size", "render {w} --size big --out {o}/v.avi"),
    ("render zero size", "render {w} --size 0x0 --out {o}/v.avi"),
    ("render bad suffix", "render {w} --out {o}/v.txt"),
    ("render negative noise", "render {w} --noise -1 --out {o}/v.avi"),
    ("render nan azimuth", "render {w} --azimuth nan --out {o}/v.avi"),
    ("render a video", "render {avi} --out {o}/v.avi"),
    ("track empty", "track {d}/empty.avi --out {o}/t.csv"),
    ("track non-video", "track {d}/notes.avi --out {o}/t.csv"),
    ("track png as mp4", "track {d}/image.mp4 --out {o}/t.csv"),
    ("track truncated", "track {d}/trunc.avi --out {o}/t.csv"),
    ("track missing", "track {d}/missing.avi --out {o}/t.csv"),
    ("track a csv", "track {w} --out {o}/t.csv"),
    ("track bad out suffix", "track {avi} --out {o}/t.json"),
    ("analyze missing", "analyze {d}/missing.csv --json -"),
    ("analyze folder", "analyze {d} --json -"),
    ("analyze unsupported", "analyze {d}/x.json --json -"),
    ("analyze non-video", "analyze {d}/notes.avi --json -"),
    ("analyze bad joints", "analyze {w} --joints tail --json -"),
    ("analyze bad period", "analyze {w} --period -1 --json -"),
    ("analyze nan period", "analyze {w} --period nan --json -"),
    ("roundtrip bad pattern", "roundtrip --pattern 0-4 --json {o}/r.json"),
    ("roundtrip negative noise", "roundtrip --pattern 1.10-4.00 --noise -1 --json {o}/r.json"),
    ("roundtrip zero cycles", "roundtrip --pattern 1.10-4.00 --cycles 0 --json {o}/r.json"),
    ("report empty", "report {d}/empty.csv --out {o}/r.html"),
    ("report missing", "report {d}/missing.csv --out {o}/r.html"),
    ("report non-video", "report {d}/notes.avi --out {o}/r.html"),
    ("batch nothing matches", "batch {d}/*.c3d --out {o}/b.jsonl"),
    ("batch missing", "batch {d}/missing.csv --out {o}/b.jsonl"),
    ("batch empty folder", "batch {d}/emptydir --out {o}/b.jsonl"),
    ("batch zero workers", "batch {w} --workers 0 --out {o}/b.jsonl"),
    ("batch bad out suffix", "batch {w} --out {o}/b.csv"),
    ("batch out is a folder", "batch {w} --out {o}/dir.jsonl"),
    ("batch out exists", "batch {w} --out {o}/exists.jsonl"),
    ("batch no scheduler", "batch {w} --scheduler tcp://127.0.0.1:9 --out {o}/b.jsonl"),
    ("batch bad scheduler", "batch {w} --scheduler nonsense --out {o}/b.jsonl"),
    ("no command args", "analyze"),
    ("unknown command", "fly"),
]


@pytest.fixture(scope="module")
def case_dir(src, tmp_path_factory):
    """The inputs folder of the command cases."""
    d = tmp_path_factory.mktemp("cases")
    (d / "empty.csv").write_bytes(b"")
    (d / "empty.avi").write_bytes(b"")
    (d / "emptydir").mkdir()
    (d / "notes.avi").write_text("this is not a video\n")
    (d / "image.mp4").write_bytes(_PNG)
    (d / "trunc.avi").write_bytes(src[".avi"].read_bytes()[:2000])
    pos = np.array(io.read_trajectory(src[".csv"]).positions)[..., :2]
    _write_csv(d / "tracks2d.csv", pos)
    return d


def _argv(template: str, src, d: Path, o: Path) -> list[str]:
    fields = dict(w=src[".csv"], avi=src[".avi"], d=d, o=o)
    return [tok.format(**fields) for tok in template.split()]


def _fresh_out(tmp_path: Path) -> Path:
    o = tmp_path / "out"
    o.mkdir()
    (o / "dir.jsonl").mkdir()
    (o / "exists.jsonl").write_text("")
    return o


@pytest.mark.parametrize("name,template", CASES)
def test_command_matrix(tmp_path, capfd, src, case_dir, name, template):
    o = _fresh_out(tmp_path)
    check_error(capfd, _argv(template, src, case_dir, o), o)


@pytest.mark.parametrize("flag", ["--json", "--jsonl"])
def test_analyze_bad_input_leaves_no_output_file(tmp_path, capfd, case_dir, flag):
    o = tmp_path / "out"
    o.mkdir()
    check_error(capfd, ["analyze", case_dir / "empty.csv", flag, o / "r.json"], o)


def test_batch_of_bad_inputs_reports_each(tmp_path, capfd, src):
    """A batch whose inputs all fail: exit 2, one summary line, one error line per input."""
    bads = []
    for sfx in (".csv", ".npz", ".c3d"):
        b = tmp_path / f"bad{sfx}"
        b.write_bytes(b"")
        bads.append(b)
    out = tmp_path / "out" / "r.jsonl"
    capfd.readouterr()
    assert main(["batch", *map(str, bads), "--out", str(out), "--workers", "1"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gaitfit: error: 3 of 3 inputs failed"), err
    recs = [json.loads(s) for s in out.read_text().splitlines()]
    assert sorted(r["input"] for r in recs) == sorted(map(str, bads))
    assert all("empty" in r["error"] for r in recs)


# ---- the real entry point: nothing escapes ---------------------------------------------------
_SUBPROCESS = ["analyze non-video", "track non-video", "batch nothing matches", "synth bad pattern"]


@pytest.mark.parametrize("name", _SUBPROCESS)
def test_subprocess_no_traceback(tmp_path, src, case_dir, name):
    template = dict(c for c in CASES if type(c) is tuple)[name]
    o = _fresh_out(tmp_path)
    before = _listing(o)
    env = {k: v for k, v in os.environ.items() if k != "GAITFIT_DEBUG"}
    res = subprocess.run(
        [sys.executable, "-m", "gaitfit", *_argv(template, src, case_dir, o)],
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )
    assert res.returncode != 0
    assert "Traceback" not in res.stderr + res.stdout
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gaitfit: error:"), res.stderr
    assert _listing(o) == before
