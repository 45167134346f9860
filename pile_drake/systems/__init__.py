"""Drake LeafSystems: thin wrappers that own ports, state and events and delegate every
computation to a core object (``pile_drake.core``, ``pile_drake.foresight``)."""

from .pile_plant import PilePlant
from .scripted_pusher import ScriptedPusher
from .raster_camera import PileRasterCamera
from .controller import LyapunovGreedyController
from .foresight_predictor import ForesightPredictor
from .inspector import PileInspector
from .pile_recorder import PileRecorder

__all__ = [
    "PilePlant",
    "ScriptedPusher",
    "PileRasterCamera",
    "LyapunovGreedyController",
    "ForesightPredictor",
    "PileInspector",
    "PileRecorder",
]
