"""The arm scenario's scene: the iiwa14 with its pusher tool, the table and the board,
loaded from Drake model directives under ``models/`` (``package://pile_drake/...``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant

from ..util.files import shipped_models_dir

ARM = "iiwa"
PUSHER_FRAME = "pusher"
BOARD_FRAME = "board"
ARM_BODIES_URDF = "iiwa14/iiwa14_primitive.urdf"
TOOL_URDF = "pusher_tool.urdf"
# The board model is the 0.5 m board: the pile's board must match it.
BOARD_MODEL_SIDE = 0.5


def scene_models_dir() -> Path:
    """The folder ``package://pile_drake/`` resolves to: ``$PILE_DRAKE_SCENE_MODELS`` if
    set, else the shipped scene (:func:`~pile_drake.util.files.shipped_models_dir`)."""
    if os.environ.get("PILE_DRAKE_SCENE_MODELS"):
        return Path(os.environ["PILE_DRAKE_SCENE_MODELS"])
    return shipped_models_dir()


def make_parser(plant: MultibodyPlant) -> Parser:
    parser = Parser(plant)
    models = scene_models_dir()
    if not (models / "package.xml").is_file():
        raise FileNotFoundError(f"the scene models are missing: no package.xml in {models}")
    parser.package_map().Add("pile_drake", str(models))
    return parser


@dataclass
class ArmScene:
    """Handles into a plant holding the arm scene."""

    plant: MultibodyPlant
    arm: object  # ModelInstanceIndex
    X_WB: RigidTransform

    @property
    def pusher_frame(self):
        return self.plant.GetFrameByName(PUSHER_FRAME)


def load_arm_scene(
    plant: MultibodyPlant, directives: str | os.PathLike | None = None, before_finalize=None
) -> ArmScene:
    """Add the scene of ``directives`` (default ``models/arm_station.dmd.yaml``) to an
    unfinalised ``plant``, finalise it and return handles. ``X_WB`` is the pose of the
    ``board`` frame (the board frame B, docs/architecture.md). ``before_finalize(plant,
    X_WB)`` may add more to the plant first (the multibody pile's bodies)."""
    path = Path(directives) if directives else scene_models_dir() / "arm_station.dmd.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"arm scenario directives {str(path)!r} not found")
    ProcessModelDirectives(LoadModelDirectives(str(path)), plant, make_parser(plant))
    if before_finalize is not None:
        before_finalize(plant, board_pose(path))  # the board's pose, from a finalised copy of the scene
    plant.Finalize()
    context = plant.CreateDefaultContext()
    X_WB = plant.GetFrameByName(BOARD_FRAME).CalcPoseInWorld(context)
    return ArmScene(plant, plant.GetModelInstanceByName(ARM), X_WB)


def make_arm_control_plant(time_step: float = 0.0) -> tuple[MultibodyPlant, object]:
    """The arm and its tool alone, base welded at the origin: the model an inverse-dynamics
    controller and the planner's IK use (the station's arm also stands at the origin)."""
    plant = MultibodyPlant(time_step)
    parser = make_parser(plant)
    models = scene_models_dir()
    (arm,) = parser.AddModels(str(models / ARM_BODIES_URDF))
    (tool,) = parser.AddModels(str(models / TOOL_URDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
    plant.WeldFrames(plant.GetFrameByName("iiwa_link_ee", arm), plant.GetFrameByName("pusher_tool_base", tool))
    plant.Finalize()
    return plant, arm


def board_pose(directives: str | os.PathLike | None = None) -> RigidTransform:
    """X_WB of the scene of ``directives``: where the board is for the arm (on a real robot,
    the board's measured pose in the robot's base frame goes into the directives)."""
    return load_arm_scene(MultibodyPlant(0.0), directives).X_WB
