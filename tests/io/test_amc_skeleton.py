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
