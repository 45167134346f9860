"""PileInspector: draws the controller's view of the loop in Meshcat, once per push.

Beside the 3D scene (drawn by ``MeshcatVisualizer`` from SceneGraph) it shows, in the
board plane to the right of the board: the current image ``I_k``, the model's predicted
image for the chosen action, the prediction made at the previous push next to the image
that actually followed (``I_k``) and their difference, the distance map ``D``, and the
Lyapunov curve (``V``, ``V_true`` and predicted ``V`` per push). On the board it draws the
target outline and the push rectangle of the action just chosen.

The history behind the curve is discrete state (a Context, not the object, owns it);
drawing happens in a publish event just after the controller decides. While Meshcat is
recording, every push's panels are separate objects whose visibility is keyed to the
push's time, so the recorded page replays them with the carrots.
"""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.common import MemoryFile
from pydrake.common.value import AbstractValue
from pydrake.geometry import InMemoryMesh, Mesh, Rgba
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ..pile.actions import push_rectangle
from ..pile.board import Board
from . import colormaps, panels

ROOT = "/pile_inspector"
PANEL = 0.2  # panel side (m)
_GAP = 0.05


def draw_texture(meshcat, path: str, png: bytes, center, width: float, height: float, z: float = 0.0):
    """A textured rectangle: one PNG (a few kB) instead of four vertices per pixel, which
    keeps live updates light and a recorded page small."""
    obj, mtl = panels.textured_quad_obj(width, height)
    mesh = Mesh(
        InMemoryMesh(
            mesh_file=MemoryFile(obj, ".obj", "panel.obj"),
            supporting_files={
                "panel.mtl": MemoryFile(mtl, ".mtl", "panel.mtl"),
                "panel.png": MemoryFile(png, ".png", "panel.png"),
            },
        )
    )
    meshcat.SetObject(path, mesh, Rgba(1, 1, 1, 1))
    meshcat.SetTransform(path, RigidTransform([center[0], center[1], z]))


def draw_text(meshcat, path: str, text: str, left_top, height: float):
    png, aspect = panels.text_png(text)
    width = height * aspect
    draw_texture(meshcat, path, png, (left_top[0] + width / 2, left_top[1] - height / 2), width, height, 0.001)


def panel_centers(board: Board) -> dict[str, tuple[float, float]]:
    """Where each image panel is drawn (board frame), right of the board."""
    x0 = board.half + 0.08 + PANEL / 2
    step = PANEL + _GAP
    top, bottom = 0.5 * (PANEL + _GAP + 0.03), -0.5 * (PANEL + _GAP + 0.03)
    return {
        "previous_prediction": (x0, top),
        "current": (x0 + step, top),
        "difference": (x0 + 2 * step, top),
        "predicted": (x0, bottom),
        "distance": (x0 + step, bottom),
    }


# Top row: what the model predicted for the last push, what followed, the difference.
# Bottom row: the prediction for the push just chosen, and the distance map.
LABELS = {
    "previous_prediction": "last push: predicted I_k",
    "current": "what followed: I_k",
    "difference": "I_k - predicted (red: more)",
    "predicted": "chosen push: predicted I_k+1",
    "distance": "D: distance to target",
}


class PileInspector(LeafSystem):
    """Inputs ``image``, ``predicted_image``, ``action``, ``lyapunov_value``,
    ``predicted_lyapunov_value``, ``carrot_poses``. No outputs: it draws into ``meshcat``.

    ``offset`` is when in each ``period`` it records (just after the controller's
    decision); it draws at ``1.5 * offset``. ``max_pushes`` sizes the history.

    .. pydrake_system::

        name: PileInspector
        input_ports:
        - image
        - predicted_image
        - action
        - lyapunov_value
        - predicted_lyapunov_value
        - carrot_poses
    """

    def __init__(
        self,
        meshcat,
        lyapunov,
        board: Board,
        period: float,
        offset: float,
        carrot_count: int,
        bar_width: float,
        max_pushes: int = 1000,
        recording: bool = False,
        X_WB: RigidTransform = RigidTransform(),
    ):
        LeafSystem.__init__(self)
        self.meshcat = meshcat
        self.X_WB = RigidTransform(X_WB)
        self.lyapunov = lyapunov
        self.board = board
        self.bar_width = float(bar_width)
        self.recording = recording
        self.period = period
        n = lyapunov.resolution
        self.n = n
        self.K = int(max_pushes)
        # State: [count, V (K), V_true (K), predicted V (K), the predicted image of the
        # previous push (N^2), the predicted image of this push (N^2)]
        self._xd = self.DeclareDiscreteState(np.concatenate([[0.0], np.full(3 * self.K, np.nan), np.zeros(2 * n * n)]))
        img = AbstractValue.Make(np.zeros((n, n), np.float32))
        self._image = self.DeclareAbstractInputPort("image", img)
        self._pred_image = self.DeclareAbstractInputPort("predicted_image", img)
        self._action = self.DeclareVectorInputPort("action", 4)
        self._V = self.DeclareVectorInputPort("lyapunov_value", 1)
        self._Vpred = self.DeclareVectorInputPort("predicted_lyapunov_value", 1)
        self._poses = self.DeclareVectorInputPort("carrot_poses", 3 * carrot_count)
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._record)
        # A publish sees the state from before the updates at its own time, so drawing
        # comes a moment after recording (both before the loop's next pause).
        self.DeclarePeriodicPublishEvent(period, 1.5 * offset, self._draw)
        self._centers = panel_centers(board)
        self._draw_static()

    # -- state -----------------------------------------------------------------------
    def history(self, context) -> dict:
        x = context.get_discrete_state(self._xd).get_value()
        k = int(x[0])
        K = self.K
        return {"V": x[1 : 1 + k], "V_true": x[1 + K : 1 + K + k], "predicted_V": x[1 + 2 * K : 1 + 2 * K + k]}

    def _record(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).get_value().copy()
        k = int(x[0])
        if k < self.K:
            K = self.K
            x[1 + k] = self._V.Eval(context)[0]
            x[1 + K + k] = self.lyapunov.true_value(self._poses.Eval(context))
            x[1 + 2 * K + k] = self._Vpred.Eval(context)[0]
            x[0] = k + 1
        p0 = 1 + 3 * self.K
        nn = self.n * self.n
        x[p0 : p0 + nn] = x[p0 + nn :]
        x[p0 + nn :] = np.asarray(self._pred_image.Eval(context), dtype=float).ravel()
        discrete_state.get_mutable_vector(self._xd).set_value(x)

    # -- drawing ---------------------------------------------------------------------
    def _draw_static(self):
        mc = self.meshcat
        mc.SetProperty("/Grid", "visible", False)
        mc.SetProperty("/Axes", "visible", False)
        # Everything drawn here is in the board frame.
        mc.SetTransform(ROOT, self.X_WB)
        # Target outline on the board, from the fine mask.
        mask = self.lyapunov.target.fine_mask.astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        for i, cnt in enumerate(contours):
            pts = self.board.to_board(cnt[:, 0, :].astype(float) + 0.5, mask.shape[0])
            pts = np.vstack([pts, pts[:1]])
            mc.SetLine(
                f"{ROOT}/target/{i}",
                np.asfortranarray(np.column_stack([pts, np.full(len(pts), 0.001)]).T),
                3.0,
                Rgba(0.1, 0.35, 0.9, 1.0),
            )
        d = self.lyapunov.D
        self._draw_panel("static/distance", "distance", colormaps.distance_colors(d))
        for name, (cx, cy) in self._centers.items():
            draw_text(mc, f"{ROOT}/labels/{name}", LABELS[name], (cx - PANEL / 2, cy + PANEL / 2 + 0.028), 0.022)
        draw_text(
            mc,
            f"{ROOT}/labels/title",
            "pile_drake: Lyapunov-greedy closed loop",
            (-self.board.half, self.board.half + 0.08),
            0.03,
        )
        mc.SetCameraPose(self.X_WB @ np.array([0.42, -0.5, 1.05]), self.X_WB @ np.array([0.42, -0.1, 0.0]))

    def _draw_panel(self, path, where, colors):
        draw_texture(self.meshcat, f"{ROOT}/{path}", panels.png_bytes(colors), self._centers[where], PANEL, PANEL)

    def _image_panel(self, path, where, image):
        self._draw_panel(path, where, colormaps.image_colors(image))

    def _draw(self, context):
        x = context.get_discrete_state(self._xd).get_value()
        k = int(x[0]) - 1
        if k < 0:
            return
        t = context.get_time()
        step_root = f"dynamic/{k}" if self.recording else "dynamic/current"
        if self.recording and k > 0:
            self.meshcat.SetProperty(f"{ROOT}/dynamic/{k - 1}", "visible", False, time_in_recording=t)
        if self.recording:
            # Hidden until its push, in the replay as well as live.
            self.meshcat.SetProperty(f"{ROOT}/{step_root}", "visible", False, time_in_recording=0.0)
            self.meshcat.SetProperty(f"{ROOT}/{step_root}", "visible", True, time_in_recording=t)
        image = np.asarray(self._image.Eval(context), dtype=float)
        predicted = np.asarray(self._pred_image.Eval(context), dtype=float)
        # The state has recorded this push: it holds this push's prediction and, before
        # it, the previous push's.
        p0, nn = 1 + 3 * self.K, self.n * self.n
        previous = x[p0 : p0 + nn].reshape(self.n, self.n)
        hist = self.history(context)
        self._image_panel(f"{step_root}/current", "current", image)
        self._image_panel(f"{step_root}/predicted", "predicted", predicted)
        if k > 0:
            self._image_panel(f"{step_root}/previous_prediction", "previous_prediction", previous)
            diff = image - previous
            self._draw_panel(f"{step_root}/difference", "difference", colormaps.difference_colors(diff, 0.5))
        action = self._action.Eval(context)
        rect = push_rectangle(action, self.bar_width)
        self.meshcat.SetLine(
            f"{ROOT}/{step_root}/push_rectangle", panels.rectangle_outline(rect, 0.02), 4.0, Rgba(0.1, 0.7, 0.2, 1.0)
        )
        self._draw_curve(step_root, hist)
        status = f"push {k}: V {hist['V'][-1]:.4f} m, predicted {hist['predicted_V'][-1]:.4f} m, V_true {hist['V_true'][-1]:.4f} m"
        draw_text(
            self.meshcat, f"{ROOT}/{step_root}/status", status, (-self.board.half, -self.board.half - 0.05), 0.025
        )

    def _draw_curve(self, step_root, hist):
        """V, V_true and predicted V against push index, in a plot below the panels."""
        x0 = self.board.half + 0.08
        width, height = 3 * PANEL + 2 * _GAP, 0.22
        y0 = -0.5 * (PANEL + _GAP + 0.03) - PANEL / 2 - 0.09 - height
        kmax = max(10, len(hist["V"]))
        vmax = max(1e-6, float(np.nanmax(np.concatenate([hist["V"], hist["V_true"], [1e-6]])))) * 1.1

        def pts(values, shift=0):
            ks = np.arange(len(values)) + shift
            ok = np.isfinite(values)
            xy = np.column_stack([x0 + width * ks[ok] / kmax, y0 + height * np.clip(values[ok], 0, vmax) / vmax])
            return np.asfortranarray(np.column_stack([xy, np.full(len(xy), 0.001)]).T)

        mc = self.meshcat
        axes = np.asfortranarray(np.array([[x0, y0 + height, 0.001], [x0, y0, 0.001], [x0 + width, y0, 0.001]]).T)
        mc.SetLine(f"{ROOT}/curve_axes", axes, 2.0, Rgba(0.2, 0.2, 0.2, 1.0))
        for name, values, shift, rgba in (
            ("V", hist["V"], 0, Rgba(0.95, 0.45, 0.05, 1.0)),
            ("V_true", hist["V_true"], 0, Rgba(0.1, 0.35, 0.9, 1.0)),
            ("predicted_V", hist["predicted_V"], 1, Rgba(0.5, 0.5, 0.5, 1.0)),
        ):
            if len(values):
                mc.SetLine(f"{ROOT}/{step_root}/curve/{name}", pts(values, shift), 3.0, rgba)
        legend = f"V (orange), V_true (blue), predicted V (grey) per push; top = {vmax:.3f} m, right = push {kmax}"
        draw_text(mc, f"{ROOT}/curve_legend", legend, (x0, y0 - 0.01), 0.02)


class CameraPanel(LeafSystem):
    """Input ``color_image`` (``ImageRgba8U``). Draws it in Meshcat beside the inspector's
    panels (board frame ``X_WB``), once per ``period`` at ``offset``: the rendered camera's
    view at the moment the controller reads it. No outputs.

    .. pydrake_system::

        name: CameraPanel
        input_ports:
        - color_image
    """

    def __init__(
        self,
        meshcat,
        board: Board,
        width: int,
        height: int,
        period: float,
        offset: float = 0.0,
        X_WB: RigidTransform = RigidTransform(),
        pixels: int = 160,
    ):
        from pydrake.systems.sensors import ImageRgba8U

        LeafSystem.__init__(self)
        self.meshcat = meshcat
        self.pixels = int(pixels)
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U(width, height)))
        c = panel_centers(board)
        step = PANEL + _GAP
        self.center = (c["difference"][0] + step, c["difference"][1])
        self.aspect = width / height
        self.DeclarePeriodicPublishEvent(period, offset, self._draw)
        meshcat.SetTransform(ROOT, RigidTransform(X_WB))
        draw_text(
            meshcat,
            f"{ROOT}/labels/camera",
            "rendered camera",
            (self.center[0] - PANEL / 2, self.center[1] + PANEL / 2 + 0.028),
            0.022,
        )

    def _draw(self, context):
        rgb = self._image.Eval(context).data[..., :3]
        h = self.pixels
        small = cv2.resize(np.ascontiguousarray(rgb), (int(round(h * self.aspect)), h), interpolation=cv2.INTER_AREA)
        draw_texture(
            self.meshcat, f"{ROOT}/camera", panels.png_bytes(small / 255.0, 1), self.center, PANEL * self.aspect, PANEL
        )
