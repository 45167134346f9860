"""The steps the diagram builders share.

Each builder (:func:`pile_drake.diagrams.build_closed_loop`, the hardware controller's,
the simulated robot's) is a short chain of steps, the way Drake's
examples/hardware_sim chains its ``Apply*`` functions: a step takes the builder and what it
needs, adds its systems with ``AddNamedSystem``, connects their ports and returns the
handles the next step needs. The steps here are the ones whose logic is the same in two
builders; each builder keeps its own steps in its own module.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from .scenario_parts import ControlTask
from .systems import LyapunovGreedyController, PilePlant


def add_scene_graph(builder: DiagramBuilder, light=None) -> SceneGraph:
    """The ``scene_graph``; with ``light`` (a ``RenderedCameraSpec``) the VTK renderer too,
    added here because it must exist before any perception geometry is registered."""
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    if light is not None:
        from .arm.camera import add_renderer

        add_renderer(scene_graph, light.light_intensity, light.light_color)
    return scene_graph


def add_pile_plant(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    physics,
    initial_state: np.ndarray,
    X_WB: RigidTransform,
    on_arm: bool = False,
    markers=None,
) -> PilePlant:
    """The ``pile_plant`` at the board's pose ``X_WB``, its geometry posed by ``scene_graph``.

    On the arm's table (``on_arm``) the arm scene already holds the board and the tool, so
    the plant draws neither. ``markers`` (a ``MarkerLayout``) puts the calibration markers
    a real board carries on this one. The caller connects ``pusher_pose``."""
    pile = builder.AddNamedSystem(
        "pile_plant",
        PilePlant(
            physics,
            initial_state,
            scene_graph,
            X_WB=X_WB,
            register_pusher_geometry=not on_arm,
            register_board_geometry=not on_arm,
            marker_layout=markers,
        ),
    )
    builder.Connect(pile.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(pile.source_id))
    return pile


def add_controller(
    builder: DiagramBuilder,
    scenario,
    task: ControlTask,
    period: float | None,
    action_mask: bool,
    pile_state_size: int | None = None,
) -> LyapunovGreedyController:
    """The greedy (or planning) ``controller`` of ``task`` with ``scenario``'s horizon and
    beam, deciding every ``period`` s (None: on request). ``action_mask`` gives it the
    ``allowed_actions`` input (an arm cannot reach every push). The caller connects it."""
    return builder.AddNamedSystem(
        "controller",
        LyapunovGreedyController(
            task.model,
            task.lyapunov,
            task.actions,
            period,
            pile_state_size=pile_state_size,
            action_mask=action_mask,
            horizon=scenario.planner.horizon,
            beam=scenario.planner.beam,
            adaptation=task.adaptation,
        ),
    )
