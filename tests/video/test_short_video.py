"""A video of a few frames is called too short, not "no point-light walker".

Found by a sweep: ``gaitfit render`` of a 1- or 2-frame CSV, then ``gaitfit analyze``
of that video, said "no frame has 5 or more persistent dots; is this a point-light
walker?" though all 13 dots are there.
"""

from __future__ import annotations

import pytest

from gaitfit.errors import GaitfitError
from gaitfit.model.camera import Camera
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.render import render_frames
from gaitfit.video.track import track_frames


@pytest.mark.parametrize("n", [1, 2, 4])
def test_few_frames_is_too_short(n):
    tr = synthesize(pattern("1.10-4.00"), fps=30.0, cycles=1)
    frames = list(render_frames(tr.slice(0, n), Camera(azimuth_deg=45.0, image_size=(320, 240))))
    assert len(frames) == n
    with pytest.raises(GaitfitError, match=f"the video has only {n} frame"):
        track_frames(frames, 30.0)
