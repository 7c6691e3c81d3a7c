"""The digital twin: ball-on-plate plant, simulated servos, virtual camera and :class:`SimRig`.

- :mod:`.plant` — :class:`BallPlant`, pymunk ball on a tilted plate (rolling factors 5/7, 3/5).
- :mod:`.servos` — :class:`ServoBank`, rate limit, lag, dead band, resolution.
- :mod:`.camera` — :class:`VirtualCamera`, OpenCV rendering with perspective, light and noise.
- :mod:`.rig` — :class:`SimRig`, both the FrameSource and the ServoBoard of the simulated
  platform (board kind ``"sim"`` for :func:`stewart_gui.core.boards.open_board`).

Importing this package registers the "sim" board kind.
"""

from __future__ import annotations

from stewart_gui.core.sim.camera import CameraConfig, VirtualCamera
from stewart_gui.core.sim.plant import BALLS, BallPlant, BallSpec, PlantConfig, ball_spec
from stewart_gui.core.sim.rig import SimConfig, SimRig
from stewart_gui.core.sim.servos import ServoBank, ServoSpec

__all__ = [
    "BALLS",
    "BallPlant",
    "BallSpec",
    "CameraConfig",
    "PlantConfig",
    "ServoBank",
    "ServoSpec",
    "SimConfig",
    "SimRig",
    "VirtualCamera",
    "ball_spec",
]
