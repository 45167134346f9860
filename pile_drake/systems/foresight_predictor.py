"""ForesightPredictor: wraps any foresight model as a system, image and action in."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


class ForesightPredictor(LeafSystem):
    """Inputs ``image`` (N x N) and ``action`` (4), and ``pile_state`` for a model that
    needs the true pile (the oracle). Output ``predicted_image`` ``f(image, action)``,
    computed on demand (e.g. to display beside the real image).

    .. pydrake_system::

        name: ForesightPredictor
        input_ports:
        - image
        - action
        - pile_state  # only when the model requires the pile state
        output_ports:
        - predicted_image
    """

    def __init__(self, model, pile_state_size: int | None = None):
        LeafSystem.__init__(self)
        self.model = model
        n = model.resolution
        self._image_port = self.DeclareAbstractInputPort("image", AbstractValue.Make(np.zeros((n, n), np.float32)))
        self._action_port = self.DeclareVectorInputPort("action", 4)
        self._state_port = None
        if model.requires_pile_state:
            if pile_state_size is None:
                raise ValueError(f"model {model.name!r} needs the pile state: pass pile_state_size")
            self._state_port = self.DeclareVectorInputPort("pile_state", pile_state_size)
        self.DeclareAbstractOutputPort(
            "predicted_image", lambda: AbstractValue.Make(np.zeros((n, n), np.float32)), self._calc
        )

    def _calc(self, context, output):
        image = self._image_port.Eval(context)
        action = np.asarray(self._action_port.Eval(context), dtype=float)
        pile_state = self._state_port.Eval(context) if self._state_port is not None else None
        predicted = self.model.predict(image, action[None, :], pile_state)[0]
        output.set_value(np.asarray(predicted, dtype=np.float32))
