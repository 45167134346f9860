"""ForesightPredictor: wraps any foresight model as a system, image and action in."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


class ForesightPredictor(LeafSystem):
    """Inputs ``image`` (N x N) and ``action`` (4). Output ``predicted_image``
    ``f(image, action)``, computed on demand (e.g. to display beside the real image)."""

    def __init__(self, model):
        LeafSystem.__init__(self)
        self.model = model
        n = model.resolution
        self._image_port = self.DeclareAbstractInputPort("image", AbstractValue.Make(np.zeros((n, n), np.float32)))
        self._action_port = self.DeclareVectorInputPort("action", 4)
        self.DeclareAbstractOutputPort(
            "predicted_image", lambda: AbstractValue.Make(np.zeros((n, n), np.float32)), self._calc
        )

    def _calc(self, context, output):
        image = self._image_port.Eval(context)
        action = np.asarray(self._action_port.Eval(context), dtype=float)
        output.set_value(np.asarray(self.model.predict(image, action[None, :])[0], dtype=np.float32))
