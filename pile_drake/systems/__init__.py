"""The closed loop's Drake LeafSystems: thin wrappers that own ports, state and events and
delegate every computation to a Drake-free object (``pile_drake.pile``, ``pile_drake.vision``,
``pile_drake.foresight``, ``pile_drake.control``, ...).
The arm's systems live in :mod:`pile_drake.arm`, the Meshcat ones in
:mod:`pile_drake.visualization`."""

from .controller import LyapunovGreedyController
from .foresight_predictor import ForesightPredictor
from .pile_plant import PilePlant
from .raster_camera import PileRasterCamera
from .rgb_to_pile_image import RgbToPileImage
from .scripted_pusher import ScriptedPusher

__all__ = [
    "PilePlant",
    "ScriptedPusher",
    "PileRasterCamera",
    "LyapunovGreedyController",
    "ForesightPredictor",
    "RgbToPileImage",
]
