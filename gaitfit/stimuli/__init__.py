"""The thesis's stimuli: actor models driven by the motion model, controls, the condition set.

- :mod:`~gaitfit.stimuli.rig`: bone transforms from any 3D walk of the 13 joints;
- :mod:`~gaitfit.stimuli.mesh`: the skinned meshes (figure, sack, teapot, broom);
- :mod:`~gaitfit.stimuli.raster`: the z-buffered Lambert rasteriser;
- :mod:`~gaitfit.stimuli.actors`: :func:`render_actor`;
- :mod:`~gaitfit.stimuli.controls`: scrambled, inverted and masked point-light controls;
- :mod:`~gaitfit.stimuli.conditions`: the thesis's condition set (Overview);
- :mod:`~gaitfit.stimuli.video`: the atomic video writer.
"""

from .actors import ACTOR_MODELS as ACTOR_MODELS
from .actors import ACTORS as ACTORS
from .actors import render_actor as render_actor
from .rig import Rig as Rig
from .rig import rig_from as rig_from
from .video import write_video as write_video

__all__ = ["ACTORS", "ACTOR_MODELS", "Rig", "render_actor", "rig_from", "write_video"]
