"""LyapunovGreedyController: u* = argmin_u V(f(I_k, u)) over the action grid, once per push."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ..control.decision import DecisionPolicy

# Discrete state: [action (4), V(I_k), predicted V, control seconds, decisions made]
_ACTION, _V, _PRED, _SECONDS, _COUNT = slice(0, 4), 4, 5, 6, 7


class LyapunovGreedyController(LeafSystem):
    """Input ``image`` (N x N), and ``pile_state`` when the model needs the true pile (the
    oracle). Outputs ``action`` (4), ``lyapunov_value`` (V of the image it decided on),
    ``predicted_lyapunov_value`` (the model's V after the chosen push) and
    ``control_seconds`` (wall time of the decision).

    It decides every ``period`` seconds starting at ``offset``, reading the image taken
    after the previous push settled; the decision is held in the Context until the next.
    With ``period=None`` it decides on request instead, as a loop against hardware needs
    (the arm's cycle is not clockwork there): input ``decision_request`` (1) counts the
    decisions asked for, and at the next step after it exceeds ``decision_count`` (an
    output), a decision is made from the image then at the input.
    Any model with the batched interface of :class:`~pile_drake.foresight.ForesightModel`
    plugs in. With ``action_mask`` it has an input ``allowed_actions`` (one 0/1 per grid
    action; the arm's executor marks the pushes it cannot reach) and chooses among the
    allowed ones only. With ``horizon`` > 1 it plans that many pushes ahead with a beam of
    width ``beam`` (:func:`~pile_drake.control.planning.plan_action`) and executes the first.
    With ``adaptation`` (:class:`~pile_drake.foresight.switched_linear.adaptation.OnlineAdaptation`, whose
    ``model`` is ``model``), each decision first lets the model learn from the last push:
    the image it decided on (kept in the Context), its action, and the image now.

    .. pydrake_system::

        name: LyapunovGreedyController
        input_ports:
        - image
        - pile_state  # only when the model requires the pile state
        - allowed_actions  # only with action_mask
        - decision_request  # only with period=None
        output_ports:
        - action
        - lyapunov_value
        - predicted_lyapunov_value
        - control_seconds
        - decision_count
    """

    def __init__(
        self,
        model,
        lyapunov,
        actions: np.ndarray,
        period: float | None,
        offset: float = 0.0,
        pile_state_size: int | None = None,
        action_mask: bool = False,
        horizon: int = 1,
        beam: int = 1,
        adaptation=None,
    ):
        LeafSystem.__init__(self)
        # the decision itself (checks, prepare, adaptation pairing, timing, search) is
        # the Drake-free loop's too; this system owns the ports and the Context's state
        self.policy = DecisionPolicy(model, lyapunov, actions, horizon, beam, adaptation)
        self.adaptation = adaptation
        self.horizon, self.beam = self.policy.horizon, self.policy.beam
        self.model = model
        self.lyapunov = lyapunov
        self.actions = self.policy.actions
        n = lyapunov.resolution
        initial = np.zeros(8)
        initial[_ACTION] = self.actions[0]
        initial[_V] = initial[_PRED] = np.nan
        self._xd = self.DeclareDiscreteState(initial)
        # the image the last decision read, for the adaptation's next pair
        self._last_image = self.DeclareDiscreteState(n * n) if adaptation is not None else None
        self._image_port = self.DeclareAbstractInputPort("image", AbstractValue.Make(np.zeros((n, n), np.float32)))
        self._state_port = None
        if model.requires_pile_state:
            if pile_state_size is None:
                raise ValueError(f"model {model.name!r} needs the pile state: pass pile_state_size")
            self._state_port = self.DeclareVectorInputPort("pile_state", pile_state_size)
        self._mask_port = None
        if action_mask:
            self._mask_port = self.DeclareVectorInputPort("allowed_actions", len(self.actions))
        self._request_port = None
        if period is None:
            self._request_port = self.DeclareVectorInputPort("decision_request", 1)
            self.DeclarePerStepDiscreteUpdateEvent(self._decide_if_requested)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._decide)
        ticket = {self.xd_ticket()}
        self.DeclareVectorOutputPort("action", 4, self._output(_ACTION), prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("lyapunov_value", 1, self._output(slice(_V, _V + 1)), prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "predicted_lyapunov_value", 1, self._output(slice(_PRED, _PRED + 1)), prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "control_seconds", 1, self._output(slice(_SECONDS, _SECONDS + 1)), prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "decision_count", 1, self._output(slice(_COUNT, _COUNT + 1)), prerequisites_of_calc=ticket
        )

    def _output(self, index):
        def calc(context, output):
            output.SetFromVector(np.atleast_1d(context.get_discrete_state(self._xd).get_value()[index]))

        return calc

    def decisions(self, context) -> int:
        return int(context.get_discrete_state(self._xd).get_value()[_COUNT])

    def _decide_if_requested(self, context, discrete_state):
        if self._request_port.Eval(context)[0] > self.decisions(context):
            self._decide(context, discrete_state)

    def _decide(self, context, discrete_state):
        image = self._image_port.Eval(context)
        old = context.get_discrete_state(self._xd).get_value()
        previous = None
        if self._last_image is not None and old[_COUNT] > 0:
            n = self.lyapunov.resolution
            previous = (context.get_discrete_state(self._last_image).get_value().reshape(n, n), old[_ACTION])
        pile_state = self._state_port.Eval(context) if self._state_port is not None else None
        allowed = self._mask_port.Eval(context) > 0.5 if self._mask_port is not None else None
        decision = self.policy.decide(image, previous, pile_state, allowed)
        new = np.empty(8)
        new[_ACTION] = decision.action
        new[_V] = decision.value
        new[_PRED] = decision.predicted_value
        new[_SECONDS] = decision.seconds
        new[_COUNT] = old[_COUNT] + 1
        discrete_state.get_mutable_vector(self._xd).set_value(new)
        if self._last_image is not None:
            discrete_state.get_mutable_vector(self._last_image).set_value(np.asarray(image, dtype=float).ravel())
