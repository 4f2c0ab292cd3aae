"""Point-light video: render a 3D trajectory to frames, track the dots back to joints.

One module per stage: :mod:`~gaitfit.video.render` (trajectory -> frames with truth),
:mod:`~gaitfit.video.frames` (decode / encode), :mod:`~gaitfit.video.detect` (dot
centres), :mod:`~gaitfit.video.link` (tracklets), :mod:`~gaitfit.video.template` and
:mod:`~gaitfit.video.label` (joint labels), :mod:`~gaitfit.video.sides` (left or right),
:mod:`~gaitfit.video.heading` (front or back quarter), :mod:`~gaitfit.video.track` (the chain).
Image coordinates: ``[x, y]`` px, x right, y down, centre of the top-left pixel (0, 0).
"""

from .detect import detect as detect
from .frames import read_frames as read_frames
from .frames import write_video as write_video
from .heading import loop_direction_test as loop_direction_test
from .label import Labelling as Labelling
from .label import label as label
from .label import label_detections as label_detections
from .label import label_tracks as label_tracks
from .link import Linker as Linker
from .link import link as link
from .render import MASK_PRESETS as MASK_PRESETS
from .render import Placement as Placement
from .render import RenderTruth as RenderTruth
from .render import cutting_schedule as cutting_schedule
from .render import gait_phase as gait_phase
from .render import placement as placement
from .render import render_frames as render_frames
from .render import render_truth as render_truth
from .render import render_video as render_video
from .sides import LeftRight as LeftRight
from .sides import decide_left_right as decide_left_right
from .track import TrackResult as TrackResult
from .track import track_frames as track_frames
from .track import track_video as track_video
from .track import track_video_result as track_video_result

__all__ = [
    "MASK_PRESETS",
    "Labelling",
    "LeftRight",
    "Linker",
    "Placement",
    "RenderTruth",
    "TrackResult",
    "cutting_schedule",
    "decide_left_right",
    "detect",
    "gait_phase",
    "label",
    "label_detections",
    "label_tracks",
    "link",
    "loop_direction_test",
    "placement",
    "read_frames",
    "render_frames",
    "render_truth",
    "render_video",
    "track_frames",
    "track_video",
    "track_video_result",
    "write_video",
]
