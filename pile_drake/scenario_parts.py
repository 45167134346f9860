"""What a scenario is made of, built from it: the pile's physics and initial state, the
target, ``V``, the action grid, the foresight model and its online adaptation. One place
for the diagram (:mod:`pile_drake.diagrams`), the Drake-free loop
(:mod:`pile_drake.loops.core_loop`) and the hardware controller; the scenario itself
(:mod:`pile_drake.scenario`) is configuration only. Imports no Drake (the multibody
pile's physics only when it is asked for)."""

from dataclasses import dataclass

import numpy as np

from .foresight.registry import make_model as registry_model
from .foresight.switched_linear.adaptation import OnlineAdaptation
from .pile.pymunk_engine import PilePhysics
from .pile.shapes import CarrotShapes
from .scenario import ClosedLoopScenario, MultibodyPile, RlsAdaptation
from .task import targets
from .task.lyapunov import LyapunovFunction


def make_pile(scenario: ClosedLoopScenario) -> tuple[PilePhysics, np.ndarray]:
    """The pile's physics (its piece shapes) and settled initial state, from ``seed``:
    pymunk's, or with the :class:`~pile_drake.scenario.MultibodyPile` plant Drake's, from
    the same shapes and spawn."""
    if isinstance(scenario.plant, MultibodyPile):
        from .multibody.physics import MultibodyPilePhysics

        return MultibodyPilePhysics.random(scenario.pile, scenario.seed, scenario.plant)
    return PilePhysics.random(scenario.pile, scenario.seed)


def make_target(scenario: ClosedLoopScenario) -> targets.TargetSet:
    """The target: ``target`` at ``target_scale``, or with ``target_fill`` > 0 the shape
    sized so that this seed's carrots cover that fraction of its area."""
    return targets.make_target(scenario.target, scenario.pile.board, effective_target_scale(scenario))


def effective_target_scale(scenario: ClosedLoopScenario) -> float:
    """The scale the target is drawn at: :func:`fitting_scale` with ``target_fill``, else
    ``target_scale``."""
    return fitting_scale(scenario) if scenario.target_fill else scenario.target_scale


def fitting_scale(scenario: ClosedLoopScenario) -> float:
    """The scale of ``target`` at which this seed's pile fills ``target_fill`` of it (the
    pieces' own areas: the shapes are drawn from the seed as the pile draws them)."""
    shapes = CarrotShapes.random(scenario.pile, np.random.default_rng(scenario.seed))
    return targets.fill_scale(scenario.target, float(shapes.areas.sum()), scenario.target_fill, scenario.pile.board)


def make_lyapunov(scenario: ClosedLoopScenario) -> LyapunovFunction:
    """``V`` of the scenario's target, resolution and norm."""
    return LyapunovFunction(make_target(scenario), scenario.resolution, scenario.norm)


def make_actions(scenario: ClosedLoopScenario) -> np.ndarray:
    """The controller's action grid, (A, 4)."""
    return scenario.action_grid.build(scenario.pile.board)


def make_adaptation(scenario: ClosedLoopScenario, model) -> tuple:
    """``(model to control with, its OnlineAdaptation)``: with the
    :class:`~pile_drake.scenario.RlsAdaptation`, the adaptation's own copy of ``model``;
    else ``model`` itself and None."""
    a = scenario.adaptation
    if not isinstance(a, RlsAdaptation):
        return model, None
    reference = None
    if a.reference:
        reference = registry_model(
            "linear", board=scenario.pile.board, resolution=scenario.resolution, model_path=a.reference
        )
    adaptation = OnlineAdaptation(model, a.forgetting, a.prior, reference)
    return adaptation.model, adaptation


def make_model(scenario: ClosedLoopScenario, physics: PilePhysics):
    """The foresight model ``model`` names (the shipped file, or ``model_path``); the
    oracle simulates ``physics`` with the scenario's push cycle."""
    return registry_model(
        scenario.model,
        physics=physics,
        cycle=scenario.push_cycle,
        resolution=scenario.resolution,
        oracle_max_simulated=scenario.oracle_max_simulated,
        oracle_proposal=scenario.oracle_proposal,
        seed=scenario.seed,
        model_path=scenario.model_path or None,
    )


@dataclass
class ControlTask:
    """What the controller decides with: the target's Lyapunov function, the action grid,
    the model to control with and its online adaptation (None without ``adapt``)."""

    lyapunov: object
    actions: np.ndarray
    model: object
    adaptation: object = None


def prepare_run(scenario: ClosedLoopScenario, model=None) -> tuple[PilePhysics, np.ndarray, ControlTask]:
    """Everything a run draws or loads before it starts, in the one order both loops use
    (the diagram and the Drake-free loop compute the very same numbers): the memory check,
    the pile (from ``scenario.seed``) and its initial state, and what the controller
    decides with (``model``, default the scenario's)."""
    scenario.check_memory()
    physics, initial_state = make_pile(scenario)
    lyapunov = make_lyapunov(scenario)
    actions = make_actions(scenario)
    if model is None:
        model = make_model(scenario, physics)
    model, adaptation = make_adaptation(scenario, model)
    return physics, initial_state, ControlTask(lyapunov, actions, model, adaptation)
