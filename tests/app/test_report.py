"""gaitfit report / analyze --plot end to end: one self-contained HTML page, the error
contract on bad input, and a headless-Chromium load without console errors.

One fit (a 1.5-cycle synthesized walker at 30 fps, 52 frames) is shared by the module.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from gaitfit.app.cli import main

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external" / "cmu-mocap"
CHROMIUM = next(
    (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)),
    None,
)
_CHROME_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--enable-logging=stderr",
    "--v=0",
    "--dump-dom",
)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    csv = d / "walker.csv"
    assert main(["synth", "--pattern", "1.10-4.00", "--cycles", "1.5", "--out", str(csv)]) == 0
    html = d / "out" / "report.html"
    assert main(["report", str(csv), "--out", str(html)]) == 0
    return d, csv, html


def test_report_is_one_self_contained_page(made):
    d, csv, html = made
    text = html.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", text, flags=re.I)
    assert refs, "the page should embed its plots"
    assert all(r.startswith("data:") for r in refs), [r[:40] for r in refs]
    assert "<script" not in text.lower() and "@import" not in text and "url(" not in text
    pngs = re.findall(r"data:image/png;base64,", text)
    assert len(pngs) >= 4  # scales, paths, fit, residuals, ellipses
    assert sorted(p.name for p in html.parent.iterdir()) == ["report.html"]  # no temp files


def test_report_table_is_the_analyze_result(made, capsys):
    """The page's numbers are analyze's result JSON for the same input (truth 0.524, 4.0)."""
    d, csv, html = made
    capsys.readouterr()
    assert main(["analyze", str(csv), "--json", "-"]) == 0
    res = json.loads(capsys.readouterr().out)
    text = html.read_text(encoding="utf-8")
    for key in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        v = res[key]["value"]
        assert v is not None, key
        assert f"{v:.4g}" in text, key
    assert abs(res["cm"]["value"] - 0.5238) < 0.005
    assert abs(res["torsion_ratio"]["value"] - 4.0) < 0.4
    for w in res["warnings"]:
        assert w.replace("'", "&#x27;") in text


def _cm_cell(text) -> float:
    """The value cell of the page's Cm row."""
    m = re.search(
        r"center of moment Cm \(Formula 1\): (.*?)</td><td class='num'>([-0-9.e]+)<", text
    )
    assert m, "no Cm row"
    return float(m.group(2))


def test_report_of_a_thesis_walker_says_body_widths(made):
    """A synthesized walker's points lie on the thesis's shoulder and hip circles: its Cm
    (0.524) is a body-width Cm and is put against 49 %/52 %."""
    _, _, html = made
    text = html.read_text(encoding="utf-8")
    assert "Cm from body widths" in text and "Cm from joint-centre widths" not in text
    assert "Cm widths: body widths" in text
    assert abs(_cm_cell(text) - 0.524) < 0.005


@pytest.mark.skipif(not (CMU / "07_01.bvh").exists(), reason="external data not present")
def test_report_of_real_mocap_names_the_joint_centre_cm(tmp_path, capsys):
    """CMU 07_01 (a real walk, a BVH skeleton of joint centres): the page and the JSON
    say the Cm is made of joint-centre widths and do not put it against 49 %/52 %; the
    value is the independent script's 0.649 (shared/data/external/README.md) within 0.03."""
    bvh = CMU / "07_01.bvh"
    html = tmp_path / "mocap.html"
    assert main(["report", str(bvh), "--out", str(html)]) == 0
    text = html.read_text(encoding="utf-8")
    assert "Cm from joint-centre widths (not comparable with the thesis" in text
    assert "Cm widths: joint centres" in text and "Cm from body widths" not in text
    v = _cm_cell(text)
    assert 0.62 < v < 0.70 and abs(v - 0.649) < 0.03, v
    capsys.readouterr()
    assert main(["analyze", str(bvh), "--json", "-"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["cm_widths"] == "joint-centre" and res["direct"]["cm_widths"] == "joint-centre"
    assert f"{res['cm']['value']:.4g}" == f"{v:.4g}"


def test_analyze_plot_writes_png(made, capsys):
    d, csv, _ = made
    png = d / "summary.png"
    assert main(["analyze", str(csv), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _bad_inputs(d):
    (d / "garbage.csv").write_text("hello,world\n1,2\n")
    (d / "notes.xyz").write_text("x\n")
    (d / "fake.mp4").write_bytes(b"this is not a video")
    return {
        "missing": d / "missing.csv",
        "wrong header": d / "garbage.csv",
        "unknown suffix": d / "notes.xyz",
        "not a video": d / "fake.mp4",
    }


@pytest.mark.parametrize("case", ["missing", "wrong header", "unknown suffix", "not a video"])
def test_report_error_contract(tmp_path, capsys, case):
    """Bad input: exit 2, exactly one 'gaitfit: error:' line, no HTML (not even partial)."""
    bad = _bad_inputs(tmp_path)[case]
    out = tmp_path / "r" / "report.html"
    before = set(tmp_path.rglob("*"))
    rc = main(["report", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gaitfit: error: "), err
    assert "Traceback" not in err
    assert not out.exists()
    assert set(tmp_path.rglob("*")) == before  # nothing new, no .part files


def test_report_out_is_a_directory(tmp_path, capsys, made):
    _, csv, _ = made
    rc = main(["report", str(csv), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("gaitfit: error: ") and "directory" in err


def _console(html_path) -> tuple[list[str], str]:
    proc = subprocess.run(
        [CHROMIUM, *_CHROME_FLAGS, html_path.resolve().as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    )
    msgs = [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]
    return msgs, proc.stdout


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed (apt-get install chromium; .ci/run tries it): "
    "the browser check of the HTML report cannot run",
)
def test_report_loads_in_headless_chromium(made, tmp_path):
    """The page loads with no console messages; its images decode (a probe script, added
    to a copy, logs each image's size); a control page with an error is caught."""
    _, _, html = made
    probe = tmp_path / "probe.html"
    script = (
        "<script>window.addEventListener('load',()=>{for(const i of document.images)"
        "{if(!i.complete||i.naturalWidth===0){console.error('broken image '+i.alt)}}"
        "console.log('images ok '+document.images.length)})</script>"
    )
    probe.write_text(html.read_text().replace("</body>", script + "</body>"))
    msgs, dom = _console(html)
    assert msgs == [], msgs
    assert "<h1>" in dom and "Indices" in dom
    msgs, _ = _console(probe)
    n = html.read_text().count("<img ")
    assert any(f"images ok {n}" in m for m in msgs), msgs
    assert not any("broken image" in m for m in msgs), msgs
    control = tmp_path / "control.html"
    control.write_text("<!DOCTYPE html><html><body><script>nosuch()</script></body></html>")
    msgs, _ = _console(control)
    assert any("ReferenceError" in m for m in msgs), "console errors are not being captured"
