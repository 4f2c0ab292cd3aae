"""``write_stimuli``: the full condition set (tiny frames), manifest, truth, resume, errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from gaitfit.app.stimuli import MANIFEST_COLUMNS, write_stimuli
from gaitfit.errors import GaitfitError
from gaitfit.stimuli.conditions import condition_set
from gaitfit.stimuli.video import read_video


def test_condition_set_counts():
    c = condition_set()
    by = {}
    for k in c:
        by[k.actor] = by.get(k.actor, 0) + 1
    assert len(c) == 41
    assert by == {"points": 13, "figure": 7, "sack": 7, "teapot": 7, "broom": 7}
    assert len(condition_set(controls=["scrambled", "masked"])) == 41 + 2 * 13
    assert len({k.name for k in condition_set(controls=["inverted"])}) == 54


@pytest.fixture(scope="module")
def stim_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("stimuli")
    rows = write_stimuli(out, size=(48, 40), controls=("scrambled", "inverted", "masked"),
                         mask_dots=6)  # fmt: skip
    return out, rows


def test_full_set_written_with_manifest_and_truth(stim_dir):
    out, rows = stim_dir
    assert len(rows) == 41 + 3 * 13
    with open(out / "manifest.csv") as fh:
        rd = csv.DictReader(fh)
        assert tuple(rd.fieldnames) == MANIFEST_COLUMNS
        man = list(rd)
    assert len(man) == len(rows)
    for r in man:
        video = out / r["file"]
        truth = json.loads(video.with_suffix("").with_suffix(".truth.json").read_text())
        assert truth["actor"] == r["actor"]
        assert float(r["torsion_ratio"]) == pytest.approx(truth["torsion_ratio"], rel=1e-5)
        fr = read_video(video)  # FFV1: lossless
        assert fr.shape == (36, 40, 48)
        assert (fr > 0).sum(axis=(1, 2)).min() > 5, r["file"]  # a visible actor
        assert np.abs(fr[0].astype(int) - fr[18]).sum() > 0, r["file"]  # moving
        np.testing.assert_array_equal(fr[0], fr[35])  # frame 36 equals frame 1
    # Figures 11 and 12: +100 % masculine / feminine motion on the sack and the teapot
    tr = {(r["actor"], r["condition"], r["level"]): float(r["torsion_ratio"]) for r in man}
    assert tr[("sack", "masculine_motion", "100")] == pytest.approx(7.62, rel=0.005)
    assert tr[("teapot", "feminine_motion", "100")] == pytest.approx(0.131, rel=0.005)
    assert tr[("figure", "androgynous", "0")] == pytest.approx(1.0)


def test_interrupted_run_resumes(stim_dir):
    out, rows = stim_dir
    victim = out / rows[5]["file"]
    truth = victim.with_suffix("").with_suffix(".truth.json")
    truth.unlink()  # as if killed between the video and its truth
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.mkv")}
    done = []
    write_stimuli(out, size=(48, 40), controls=("scrambled", "inverted", "masked"), mask_dots=6,
                  progress=lambda i, n, name, skipped: done.append(skipped))  # fmt: skip
    assert truth.exists()
    assert done.count(False) == 1
    after = {p.name: p.stat().st_mtime_ns for p in out.glob("*.mkv")}
    changed = [k for k in before if before[k] != after[k]]
    assert changed == [victim.name]
    assert not list(out.glob(".*part*"))  # no temporary files left


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"size": "64"}, "WIDTHxHEIGHT"),
        ({"size": (4, 4)}, "at least 8"),
        ({"levels": "0,abc"}, "comma-separated"),
        ({"levels": [0, -100]}, "above -100"),
        ({"levels": [50, 50]}, "repeat"),
        ({"cycles": 0}, "whole number"),
        ({"cycles": 1.5}, "whole number"),
        ({"azimuth": float("nan")}, "finite"),
        ({"controls": ["blurred"]}, "unknown control"),
        ({"actors": ["cat"]}, "unknown actor"),
    ],
)
def test_bad_arguments_raise(tmp_path, kw, match):
    with pytest.raises(GaitfitError, match=match):
        write_stimuli(tmp_path / "s", **kw)
    assert not (tmp_path / "s" / "manifest.csv").exists()


def test_out_is_a_file(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(GaitfitError, match="is a file"):
        write_stimuli(f)


def test_render_actor_file_from_a_csv(tmp_path):
    from gaitfit import io
    from gaitfit.app.stimuli import render_actor_file
    from gaitfit.model.patterns import pattern
    from gaitfit.model.walker import synthesize

    tr = synthesize(pattern("0.98-0.25", torso_length=500.0), fps=30, cycles=1, units="mm")
    pos = tr.positions.copy()
    pos[3:5, 2] = np.nan  # a gap in the left shoulder
    src = tmp_path / "walker.csv"
    io.write_trajectory(src, tr.with_positions(pos))
    out = tmp_path / "walker_teapot.mkv"
    truth = render_actor_file(src, out, actor="teapot", size="64x48", control="inverted")
    assert truth["filled_samples"] == 6 and truth["control"] == "inverted"
    fr = read_video(out)
    assert fr.shape == (35, 48, 64) and (fr > 0).any()
    assert json.loads((tmp_path / "walker_teapot.truth.json").read_text())["actor"] == "teapot"
    with pytest.raises(GaitfitError, match="mkv"):
        render_actor_file(src, tmp_path / "x.gif")
    with pytest.raises(GaitfitError, match="point lights"):
        render_actor_file(src, tmp_path / "y.mkv", actor="broom", control="masked")
    assert not (tmp_path / "y.mkv").exists()
