"""The containers every stage shares: trajectories, walker parameters, rotations, and the
body frame read off the joints (:mod:`gaitfit.core.bodyframe`)."""

from .params import WalkerParams as WalkerParams
from .trajectory import JOINT_INDEX as JOINT_INDEX
from .trajectory import JOINTS as JOINTS
from .trajectory import Trajectory as Trajectory
