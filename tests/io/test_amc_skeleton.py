"""An AMC without its ASF beside it: the message names the command-line option.

Found by a sweep: ``gaitfit analyze 35_01.amc`` copied alone into a folder said
"pass asf=PATH", the Python keyword, where the command line takes ``--asf PATH``.
"""

from __future__ import annotations

import pytest

from gaitfit.errors import GaitfitError
from gaitfit.io import read_amc


def test_missing_skeleton_names_the_option(tmp_path):
    amc = tmp_path / "35_01.amc"
    amc.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n")
    with pytest.raises(GaitfitError, match=r"cannot find its skeleton 35\.asf .*--asf PATH"):
        read_amc(amc)


CMU = (
    __import__("pathlib").Path(__file__).resolve().parents[2]
    / ".."
    / "shared"
    / "data"
    / ("external/cmu-mocap")
)


@pytest.mark.skipif(not (CMU / "35.asf").exists(), reason="external data not present")
def test_render_and_report_take_asf(tmp_path, capsys):
    # render and report read an .amc whose skeleton lies elsewhere, as analyze does
    import shutil

    from gaitfit.app.cli import main

    amc = tmp_path / "35_01.amc"
    shutil.copy(CMU / "35_01.amc", amc)
    out = tmp_path / "x.mkv"
    assert main(["render", str(amc), "--asf", str(CMU / "35.asf"), "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    assert main(["render", str(amc), "--out", str(tmp_path / "y.mkv")]) == 2  # no skeleton
    assert "--asf PATH" in capsys.readouterr().err
    assert not (tmp_path / "y.mkv").exists()
