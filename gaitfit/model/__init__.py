"""The synthesis side: the thesis's 3D walker, its patterns, Cutting's walker, the camera."""

from .camera import Camera as Camera
from .patterns import PATTERNS as PATTERNS
from .patterns import exaggerate as exaggerate
from .patterns import pattern as pattern
from .walker import positions as positions
from .walker import synthesize as synthesize
