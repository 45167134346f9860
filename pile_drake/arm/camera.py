"""The rendered top-down (or oblique) camera: an RgbdSensor with RenderEngineVtk on the
closed loop's SceneGraph and the RgbToPileImage that turns its colour image into the
pile image."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    LightParameter,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    Rgba,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ..pile.board import Board
from ..systems.rgb_to_pile_image import RgbToPileImage
from .config import RenderedCameraSpec

RENDERER = "pile_drake_vtk"


def add_renderer(scene_graph, intensity: float = 1.0, color=(1.0, 1.0, 1.0)) -> None:
    """Add the VTK renderer (headless), before any perception geometry is registered.

    One directional light straight down in the world (not VTK's default headlight): the
    carrots' top faces then look the same from any camera pose and their vertical sides
    are dark, so the colour threshold sees each piece's footprint, as the raster camera
    does, and an oblique camera does not count the sides it sees. ``intensity`` and
    ``color`` (RGB in [0, 1]) change the light, as a real room's lighting varies."""
    if not scene_graph.HasRenderer(RENDERER):
        light = LightParameter(
            type="directional",
            frame="world",
            direction=[0.0, 0.0, -1.0],
            intensity=float(intensity),
            color=Rgba(*[float(c) for c in color], 1.0),
        )
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams(lights=[light])))


@dataclass
class RenderedCamera:
    sensor: RgbdSensor
    to_image: RgbToPileImage
    X_WC: RigidTransform
    info: CameraInfo


def camera_pose(spec: RenderedCameraSpec, X_WB: RigidTransform) -> RigidTransform:
    return X_WB @ RigidTransform(RotationMatrix(spec.rotation_BC()), spec.eye)


def add_camera_sensor(
    builder, scene_graph, spec: RenderedCameraSpec, X_WB: RigidTransform
) -> tuple[RgbdSensor, RigidTransform, CameraInfo]:
    """An ``RgbdSensor`` (named ``rendered_camera``) at ``spec``'s pose (given in B): the
    sensor, its pose X_WC and its intrinsics."""
    spec.validate()
    add_renderer(scene_graph, spec.light_intensity, spec.light_color)
    info = CameraInfo(spec.width, spec.height, spec.fov_y)
    core = RenderCameraCore(RENDERER, info, ClippingRange(0.01, 10.0), RigidTransform())
    X_WC = camera_pose(spec, X_WB)
    sensor = builder.AddNamedSystem(
        "rendered_camera",
        RgbdSensor(
            scene_graph.world_frame_id(),
            X_WC,
            ColorRenderCamera(core, False),
            DepthRenderCamera(core, DepthRange(0.01, 9.9)),
        ),
    )
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor, X_WC, info


def add_rendered_camera(
    builder,
    scene_graph,
    spec: RenderedCameraSpec,
    X_WB: RigidTransform,
    board: Board,
    resolution: int,
    plane_height: float,
) -> RenderedCamera:
    """An ``RgbdSensor`` at ``spec``'s pose (given in B) and its ``RgbToPileImage``."""
    sensor, X_WC, info = add_camera_sensor(builder, scene_graph, spec, X_WB)
    to_image = builder.AddNamedSystem(
        "rgb_to_pile_image", RgbToPileImage(info, X_WC, X_WB, board, resolution, plane_height)
    )
    builder.Connect(sensor.color_image_output_port(), to_image.GetInputPort("color_image"))
    return RenderedCamera(sensor, to_image, X_WC, info)
