"""PilePlant: the carrot pile as a Drake system with its whole state in the Context."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    Convex,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from ..pile.pymunk_engine import PilePhysics
from ..pile.state import PusherPose, heading_of

CARROT_RGBA = Rgba(0.95, 0.45, 0.05, 1.0)
PUSHER_RGBA = Rgba(0.25, 0.25, 0.3, 1.0)
BOARD_RGBA = Rgba(0.93, 0.88, 0.78, 1.0)
RIM_RGBA = Rgba(0.55, 0.4, 0.25, 1.0)
MARKER_RGBA = Rgba(1.0, 1.0, 1.0, 1.0)  # the texture's own colours


def pusher_pose_in_board(X_WB: RigidTransform, X_WP: RigidTransform) -> PusherPose:
    """The planar pusher pose (x, y, heading, height) in B of a pusher frame P in W."""
    X_BP = X_WB.inverse() @ X_WP
    p = X_BP.translation()
    R = X_BP.rotation().matrix()
    return PusherPose(float(p[0]), float(p[1]), heading_of(R[0, 0], R[1, 0]), float(p[2]))


def board_pose_of_pusher(X_WB: RigidTransform, pose: PusherPose) -> RigidTransform:
    """Inverse of :func:`pusher_pose_in_board` for a level pusher."""
    return X_WB @ RigidTransform(RotationMatrix.MakeZRotation(pose.theta), [pose.x, pose.y, pose.z])


def register_markers(scene_graph, layout, board, X_WB: RigidTransform, source_id=None) -> None:
    """The calibration markers (:mod:`pile_drake.vision.calibration`) on the board's plane beyond
    its corners, textured for a rendered camera, so that the simulated camera is calibrated
    from its own image as a real one is (under ``source_id``, else a new source)."""
    import tempfile
    from pathlib import Path

    from ..vision.marker_sheet import marker_texture_files

    if source_id is None:
        source_id = scene_graph.RegisterSource("pile_markers")
    folder = Path(tempfile.gettempdir()) / "pile_drake_markers"
    for marker_id, (png, (x, y), side) in marker_texture_files(layout, board, folder).items():
        X_WG = X_WB @ RigidTransform([x, y, -0.0005])  # top face on the board's plane
        gid = scene_graph.RegisterAnchoredGeometry(
            source_id, GeometryInstance(X_WG, Box(side, side, 0.001), f"marker_{marker_id}")
        )
        scene_graph.AssignRole(source_id, gid, MakePhongIllustrationProperties(MARKER_RGBA.rgba))
        props = _perception(MARKER_RGBA, 4)
        props.AddProperty("phong", "diffuse_map", str(png))
        scene_graph.AssignRole(source_id, gid, props)


def _perception(rgba: Rgba, label: int) -> PerceptionProperties:
    props = PerceptionProperties()
    props.AddProperty("phong", "diffuse", rgba)
    props.AddProperty("label", "id", RenderLabel(label))
    return props


class PilePlant(LeafSystem):
    """Carrot pile pushed by a bar, simulated by pymunk (:class:`PilePhysics`) or by
    Drake's contact physics (:class:`~pile_drake.multibody.physics.MultibodyPilePhysics`:
    any object with that interface).

    Input ``pusher_pose`` (``RigidTransform``, P in W). Outputs ``carrot_poses`` (3n:
    x, y, theta in B), ``pile_state`` (the whole discrete state, for the oracle) and, when
    given a SceneGraph, ``geometry_pose``. The discrete state is the pile state vector
    of :class:`~pile_drake.pile.state.PileLayout`, updated every ``time_step``: cloning a
    Context clones the pile, and Contexts never share anything.

    With ``scene_graph`` the plant registers the board and its rim (anchored; unless
    ``register_board_geometry`` is False: the arm scene has its own board model), every
    carrot (a Drake ``Convex`` extruded from its polygon) and, unless
    ``register_pusher_geometry`` is False (an arm carries its own tool), the bar, each
    with illustration and perception roles; with ``marker_layout`` (a
    :class:`~pile_drake.vision.calibration.MarkerLayout`), the four calibration markers beyond
    the board's corners, textured for a rendered camera.

    .. pydrake_system::

        name: PilePlant
        input_ports:
        - pusher_pose
        output_ports:
        - carrot_poses
        - pile_state
        - geometry_pose  # only with a SceneGraph
    """

    def __init__(
        self,
        physics: PilePhysics,
        initial_state: np.ndarray,
        scene_graph=None,
        X_WB: RigidTransform = RigidTransform(),
        carrot_height: float | None = None,
        register_pusher_geometry: bool = True,
        register_board_geometry: bool = True,
        marker_layout=None,
    ):
        LeafSystem.__init__(self)
        self.physics = physics
        self.layout = physics.layout
        self.X_WB = RigidTransform(X_WB)
        if carrot_height is None:  # the physics' own pieces (the multibody pile's), else 15 mm
            carrot_height = getattr(physics, "carrot_height", 0.015)
        self.carrot_height = float(carrot_height)
        n = physics.params.count
        initial_state = np.asarray(initial_state, dtype=float)
        self.layout.pieces(initial_state)  # validates the size
        self._xd = self.DeclareDiscreteState(initial_state)
        self._pusher_port = self.DeclareAbstractInputPort("pusher_pose", AbstractValue.Make(RigidTransform()))
        self.DeclarePeriodicDiscreteUpdateEvent(physics.params.time_step, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "carrot_poses", 3 * n, self._calc_carrot_poses, prerequisites_of_calc={self.xd_ticket()}
        )
        self.DeclareVectorOutputPort(
            "pile_state", self.layout.size, self._calc_pile_state, prerequisites_of_calc={self.xd_ticket()}
        )
        self.source_id = None
        if scene_graph is not None:
            self._register_geometry(scene_graph, register_pusher_geometry, register_board_geometry)
            if marker_layout is not None:
                self._register_markers(scene_graph, marker_layout)
            self.DeclareAbstractOutputPort(
                "geometry_pose",
                lambda: AbstractValue.Make(FramePoseVector()),
                self._calc_geometry_pose,
                prerequisites_of_calc={self.xd_ticket()},
            )

    # -- state access ----------------------------------------------------------------
    def get_pile_state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value().copy()

    def set_pile_state(self, context, state) -> None:
        state = np.asarray(state, dtype=float)
        self.layout.pieces(state)
        context.get_mutable_discrete_state(self._xd).set_value(state)

    # -- events and outputs ----------------------------------------------------------
    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._xd).get_value()
        if self._pusher_port.HasValue(context):
            pusher = pusher_pose_in_board(self.X_WB, self._pusher_port.Eval(context))
        else:
            pusher = self.layout.pusher(state)  # no pusher connected: the bar stays put
        discrete_state.get_mutable_vector(self._xd).set_value(self.physics.step(state, pusher))

    def _calc_carrot_poses(self, context, output):
        state = context.get_discrete_state(self._xd).get_value()
        output.SetFromVector(self.layout.carrot_poses(state).ravel())

    def _calc_pile_state(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._xd).get_value())

    # -- geometry --------------------------------------------------------------------
    def _register_geometry(self, scene_graph, register_pusher: bool, register_board: bool):
        params = self.physics.params
        sid = scene_graph.RegisterSource("pile_plant")
        self.source_id = sid
        board_side, half = params.board_side, params.board.half
        anchored = []
        if register_board:
            anchored.append(("board", Box(board_side, board_side, 0.02), [0, 0, -0.01], BOARD_RGBA, 1))
        if register_board and params.rim_walls:
            t, hgt = 0.02, 0.03
            anchored += [
                ("rim_+y", Box(board_side + 2 * t, t, hgt), [0, half + t / 2, hgt / 2], RIM_RGBA, 2),
                ("rim_-y", Box(board_side + 2 * t, t, hgt), [0, -half - t / 2, hgt / 2], RIM_RGBA, 2),
                ("rim_+x", Box(t, board_side, hgt), [half + t / 2, 0, hgt / 2], RIM_RGBA, 2),
                ("rim_-x", Box(t, board_side, hgt), [-half - t / 2, 0, hgt / 2], RIM_RGBA, 2),
            ]
        for name, shape, xyz, rgba, label in anchored:
            X_WG = self.X_WB @ RigidTransform(xyz)
            gid = scene_graph.RegisterAnchoredGeometry(sid, GeometryInstance(X_WG, shape, name))
            self._assign_roles(scene_graph, sid, gid, rgba, label)
        self._carrot_frames = []
        for i, verts in enumerate(self.physics.shapes.vertices):
            frame = scene_graph.RegisterFrame(sid, GeometryFrame(f"carrot_{i}"))
            k = len(verts)
            pts = np.zeros((3, 2 * k))
            pts[:2, :k] = verts.T
            pts[:2, k:] = verts.T
            pts[2, k:] = self.carrot_height
            gid = scene_graph.RegisterGeometry(
                sid, frame, GeometryInstance(RigidTransform(), Convex(pts, f"carrot_{i}"), f"carrot_{i}")
            )
            self._assign_roles(scene_graph, sid, gid, CARROT_RGBA, 10)
            self._carrot_frames.append(frame)
        self._pusher_frame = None
        if register_pusher:
            frame = scene_graph.RegisterFrame(sid, GeometryFrame("pusher"))
            bar_height = 0.05
            shape = Box(params.bar_thickness, params.bar_width, bar_height)
            gid = scene_graph.RegisterGeometry(
                sid, frame, GeometryInstance(RigidTransform([0, 0, bar_height / 2]), shape, "pusher_bar")
            )
            self._assign_roles(scene_graph, sid, gid, PUSHER_RGBA, 3)
            self._pusher_frame = frame

    def _register_markers(self, scene_graph, layout):
        register_markers(scene_graph, layout, self.physics.params.board, self.X_WB, self.source_id)

    @staticmethod
    def _assign_roles(scene_graph, sid, gid, rgba, label):
        illus: IllustrationProperties = MakePhongIllustrationProperties(rgba.rgba)
        scene_graph.AssignRole(sid, gid, illus)
        scene_graph.AssignRole(sid, gid, _perception(rgba, label))

    def _calc_geometry_pose(self, context, output):
        state = context.get_discrete_state(self._xd).get_value()
        poses = output.get_mutable_value()
        poses.clear()
        if hasattr(self.physics, "carrot_transforms"):  # a 3D pile: tilted and stacked pieces as they are
            for frame, X_BC in zip(self._carrot_frames, self.physics.carrot_transforms(state)):
                poses.set_value(frame, self.X_WB @ X_BC)
        else:
            for frame, (x, y, th) in zip(self._carrot_frames, self.layout.carrot_poses(state)):
                poses.set_value(frame, self.X_WB @ RigidTransform(RotationMatrix.MakeZRotation(th), [x, y, 0.0]))
        if self._pusher_frame is not None:
            bar = getattr(self.physics, "bar_pose", self.layout.pusher)  # where the bar is, if it lags the command
            poses.set_value(self._pusher_frame, board_pose_of_pusher(self.X_WB, bar(state)))
