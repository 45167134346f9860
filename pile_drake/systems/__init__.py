"""Drake LeafSystems: thin wrappers that own ports, state and events and delegate every
computation to a core object (``pile_drake.core``, ``pile_drake.foresight``)."""

from .pile_plant import PilePlant
from .scripted_pusher import ScriptedPusher
from .raster_camera import PileRasterCamera
from .controller import LyapunovGreedyController
from .foresight_predictor import ForesightPredictor
from .inspector import PileInspector
from .pile_recorder import PileRecorder
from .rgb_to_pile_image import RgbToPileImage
from .arm_push_executor import ArmPushExecutor, ArmTrackingMonitor, BodyPoseSelector

__all__ = [
    "PilePlant",
    "ScriptedPusher",
    "PileRasterCamera",
    "LyapunovGreedyController",
    "ForesightPredictor",
    "PileInspector",
    "PileRecorder",
    "RgbToPileImage",
    "ArmPushExecutor",
    "ArmTrackingMonitor",
    "BodyPoseSelector",
]
