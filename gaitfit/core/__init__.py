"""The containers every stage shares: trajectories, walker parameters, rotations."""

from .params import WalkerParams as WalkerParams
from .trajectory import JOINT_INDEX as JOINT_INDEX
from .trajectory import JOINTS as JOINTS
from .trajectory import Trajectory as Trajectory
