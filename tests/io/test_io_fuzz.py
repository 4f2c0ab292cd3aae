"""Property test: every mocap reader, fed random bytes or mutated copies of the real files
(truncated, byte-flipped, spliced), returns a valid canonical Trajectory or raises
GaitfitError -- never another exception, never a hang (hypothesis deadline per example).
"""

from __future__ import annotations

import tempfile
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitfit.core.trajectory import JOINTS, Trajectory
from gaitfit.errors import GaitfitError
from gaitfit.io import read_amc, read_bvh, read_c3d, read_kinect, read_trc, write_trc

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
CMU = DATA / "cmu-mocap"
pytestmark = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"real mocap data directory {DATA} is not checked out"
)

_TMP = Path(tempfile.mkdtemp(prefix="gaitfit-fuzz-"))
_SOURCES: dict[str, bytes] = {}


def _source(suffix: str) -> bytes:
    if suffix not in _SOURCES:
        if suffix == ".trc":
            write_trc(_TMP / "real.trc", read_c3d(CMU / "02_01.c3d"))
            _SOURCES[suffix] = (_TMP / "real.trc").read_bytes()
        else:
            name = {
                ".c3d": CMU / "02_01.c3d",
                ".bvh": CMU / "131_01.bvh",
                ".amc": CMU / "35_01.amc",
                ".asf": CMU / "35.asf",
                ".txt": DATA / "kinectgait" / "Person002_walk1.txt",
            }[suffix]
            _SOURCES[suffix] = name.read_bytes()
    return _SOURCES[suffix]


@st.composite
def mutated(draw, suffix: str):
    """Random bytes, or the real file truncated / with bytes flipped / with a chunk deleted."""
    src = _source(suffix)
    kind = draw(st.sampled_from(["random", "truncate", "flip", "flip_head", "splice"]))
    if kind == "random":
        return draw(st.binary(min_size=0, max_size=4096))
    if kind == "truncate":
        return src[: draw(st.integers(0, len(src) - 1))]
    b = bytearray(src)
    if kind == "splice":
        i = draw(st.integers(0, len(b) - 1))
        j = draw(st.integers(i, min(len(b), i + 2000)))
        return bytes(b[:i] + b[j:])
    hi = min(len(b), 4096) if kind == "flip_head" else len(b)  # header/params/hierarchy
    for _ in range(draw(st.integers(1, 12))):
        b[draw(st.integers(0, hi - 1))] = draw(st.integers(0, 255))
    return bytes(b)


def _check(reader, path: Path, **kw) -> None:
    try:
        tr = reader(path, **kw)
    except GaitfitError as e:
        msg = str(e)
        assert msg and "\n" not in msg  # one line for the CLI
        return
    assert isinstance(tr, Trajectory) and tr.joints == JOINTS and tr.coords == "world"
    pos = np.asarray(tr.positions)
    assert pos.ndim == 3 and pos.shape[1:] == (13, 3) and pos.shape[0] >= 1
    assert not np.any(np.isinf(pos)) and np.any(np.isfinite(pos))
    assert np.all(np.isfinite(tr.times)) and np.isfinite(tr.fps) and tr.fps > 0


_SETTINGS = settings(
    max_examples=50,
    deadline=timedelta(seconds=3),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=True,
)

_READERS = {".c3d": read_c3d, ".trc": read_trc, ".bvh": read_bvh, ".txt": read_kinect}


@pytest.mark.parametrize("suffix", list(_READERS))
def test_reader_never_raises_other_errors(suffix):
    warm = _TMP / f"warm{suffix}"  # load, import and parse once outside the timed examples
    warm.write_bytes(_source(suffix))
    assert _READERS[suffix](warm).n_frames > 0

    @_SETTINGS
    @given(data=mutated(suffix))
    def run(data):
        p = _TMP / f"fuzz{suffix}"
        p.write_bytes(data)
        _check(_READERS[suffix], p)

    run()


def test_amc_reader_with_mutated_amc_or_asf():
    (_TMP / "35.asf").write_bytes(_source(".asf"))

    @_SETTINGS
    @given(amc=mutated(".amc"), asf=mutated(".asf"), which=st.sampled_from(["amc", "asf"]))
    def run(amc, asf, which):
        a = _TMP / "35_01.amc"
        s = _TMP / "skel.asf"
        a.write_bytes(amc if which == "amc" else _source(".amc"))
        s.write_bytes(asf if which == "asf" else _source(".asf"))
        _check(read_amc, a, asf=s)

    run()
