"""Interactive inspection in Meshcat: try any action with any model while the loop waits.

Sliders choose an action (x, y, theta, l) and a model; while the loop is paused between
pushes, every change shows that action's push rectangle, the chosen model's predicted image
(in the "explore" panel) and its predicted V. Buttons: "Step one push", "Run to the end",
"Stop".
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.geometry import Rgba

from ..pile.actions import push_rectangle, validate_action
from . import colormaps, panels
from .inspector import PANEL, ROOT, draw_text, draw_texture, panel_centers

STEP, RUN, STOP = "Step one push", "Run to the end", "Stop"
SLIDERS = ("x (m)", "y (m)", "theta (rad)", "l (m)")


class ActionExplorer:
    """Meshcat controls over one closed loop (``pile_drake.diagrams.ClosedLoop``).

    ``models`` maps a name to a foresight model; the slider "model" indexes it in order."""

    def __init__(self, meshcat, loop, models: dict):
        self.meshcat = meshcat
        self.loop = loop
        self.models = dict(models)
        self.names = list(self.models)
        board = loop.physics.params.board
        lengths = loop.scenario.action_grid.lengths
        m = meshcat
        m.AddSlider(SLIDERS[0], -board.half, board.half, 0.01, 0.0)
        m.AddSlider(SLIDERS[1], -board.half, board.half, 0.01, 0.0)
        m.AddSlider(SLIDERS[2], -np.pi, np.pi, 0.05, 0.0)
        m.AddSlider(SLIDERS[3], min(lengths), max(lengths), 0.01, float(np.median(lengths)))
        self.model_slider = "model: " + ", ".join(f"{i}={n}" for i, n in enumerate(self.names))
        m.AddSlider(self.model_slider, 0, len(self.names) - 1, 1, 0)
        for b in (STEP, RUN, STOP):
            m.AddButton(b)
        self._clicks = {b: m.GetButtonClicks(b) for b in (STEP, RUN, STOP)}
        self._last = None
        self.running = False
        cx, cy = panel_centers(board)["distance"]
        self._center = (cx + PANEL + 0.05, cy)

    def slider_action(self) -> tuple[np.ndarray, str]:
        u = np.array([self.meshcat.GetSliderValue(s) for s in SLIDERS])
        i = int(round(self.meshcat.GetSliderValue(self.model_slider)))
        return u, self.names[min(max(i, 0), len(self.names) - 1)]

    def _clicked(self, name) -> bool:
        n = self.meshcat.GetButtonClicks(name)
        hit = n > self._clicks[name]
        self._clicks[name] = n
        return hit

    def preview(self, context) -> dict | None:
        """Draw the sliders' action with the chosen model; returns what was shown."""
        action, name = self.slider_action()
        try:
            action = validate_action(action, self.loop.physics.params.board)
        except ValueError:
            return None
        model = self.models[name]
        diagram = self.loop.diagram
        image = diagram.GetOutputPort("image").Eval(context)
        state = self.loop.plant.get_pile_state(self.loop.plant.GetMyContextFromRoot(context))
        predicted = model.predict(image, action[None], state)[0]
        value = self.loop.lyapunov.value(predicted)
        m = self.meshcat
        draw_texture(
            m, f"{ROOT}/explore/image", panels.png_bytes(colormaps.image_colors(predicted)), self._center, PANEL, PANEL
        )
        m.SetLine(
            f"{ROOT}/explore/push_rectangle",
            panels.rectangle_outline(push_rectangle(action, self.loop.scenario.pile.bar_width), 0.025),
            4.0,
            Rgba(0.8, 0.1, 0.7, 1.0),
        )
        label = f"explore: {name}, predicted V = {value:.4f} m"
        draw_text(
            m, f"{ROOT}/explore/label", label, (self._center[0] - PANEL / 2, self._center[1] + PANEL / 2 + 0.028), 0.022
        )
        shown = {"action": action, "model": name, "predicted_V": value, "predicted_image": predicted}
        return shown

    def wait(self, context, poll_seconds: float = 0.05, timeout: float | None = None) -> str:
        """Block between pushes until a button says what to do: ``"step"``, ``"run"``
        (never waits again) or ``"stop"``; slider changes redraw the preview meanwhile."""
        if self.running:
            return "run"
        start = time.monotonic()
        while True:
            if self._clicked(STOP):
                return "stop"
            if self._clicked(RUN):
                self.running = True
                return "run"
            if self._clicked(STEP):
                return "step"
            current = self.slider_action()
            key = (tuple(np.round(current[0], 6)), current[1])
            if key != self._last:
                self._last = key
                self.preview(context)
            if timeout is not None and time.monotonic() - start > timeout:
                return "timeout"
            time.sleep(poll_seconds)
