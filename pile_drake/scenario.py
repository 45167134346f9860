"""Scenario dataclasses for the closed loop, loadable from YAML with Drake's
``yaml_load_typed``. (No ``from __future__ import annotations`` here: Drake's YAML loader
reads the field types at run time.) Importing this module does not import Drake, so
sweep workers can build scenarios; only the YAML loaders do."""

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .arm.config import ArmPushCycle, RenderedCameraSpec
from .pile.actions import ActionGridSpec
from .util.config import POSITIVE, SEED, Range, Validated, check_mapping
from .task.lyapunov import LyapunovFunction
from .control.planning import check_plan
from .pile.params import PLANTS, PileParams
from .pile.shapes import CarrotShapes
from .pile.pymunk_engine import PilePhysics
from .util.resources import check_memory, closed_loop_memory
from .pile.push_cycle import PushCycle
from .task.targets import NORMS, TargetSet, fill_scale, make_target
from .foresight.switched_linear.adaptation import FORGETTING, PRIOR, OnlineAdaptation
from .foresight.registry import MODEL_NAMES, ORACLE_PROPOSALS, make_model
from .multibody.config import MultibodyPileConfig


CAMERAS = ("raster", "rendered")

# Pushes a run may ask for: a run of 20,000 was measured with flat memory; a day of pushes
# at the 4 s period is 21,600.
MAX_PUSHES = 100_000


@dataclass
class ClosedLoopScenario(Validated):
    """Everything that defines one closed-loop run.

    ``target`` is a built-in shape name (square, circle, pentagon, L, ring) or the path of
    a square mask image, scaled by ``target_scale``, or with ``target_fill`` (0 < f <= 1)
    sized so that the pile's carrots cover that fraction of its area (a fair target for
    large piles: 200 pieces do not fit in the default square); ``norm`` is the distance
    p-norm (1, 2 or inf); ``model`` a name from :data:`pile_drake.foresight.MODEL_NAMES` (default ``linear``, the shipped
    switched-linear model). The pile's piece count is
    ``pile.count``. ``oracle_max_simulated`` caps how many candidate pushes the oracle
    simulates per step (the rest of the touching ones are not scored), and
    ``oracle_proposal`` which ones: those the named shipped model predicts best,
    ``random``, or ``auto`` (the default: the shipped linear model where it fits the
    board and resolution, else random). ``model_path``
    points a learned model at a file other than the shipped one.

    ``arm``: the iiwa executes the pushes (``arm_cycle``; use :func:`arm_scenario` for the
    push cycle the arm needs). ``camera``: ``"raster"`` (area-exact rasterisation of the
    carrot polygons) or ``"rendered"`` (a VTK-rendered colour camera at
    ``rendered_camera`` and ``RgbToPileImage``). ``plant``: the pile's physics,
    ``"pymunk"`` (the paper's 2D simulator) or ``"multibody"`` (the pieces as free bodies
    in Drake's contact physics, ``multibody``; the same pile for the same seed).
    ``horizon``: pushes the controller looks ahead (1, the default, is the paper's greedy
    step; more plans by a beam search of width ``beam``, :mod:`pile_drake.control.planning`).
    ``adapt``: the switched-linear model learns from every push it executes
    (:mod:`pile_drake.foresight.switched_linear.adaptation`, forgetting factor ``adapt_forgetting``,
    prior covariance ``adapt_prior``); ``adapt_reference``, a switched-linear model file
    scored on the same pushes beside it and never used to control (the report's bound:
    the same fit made on the pile's own pairs)."""

    seed: int = 0
    model: str = "linear"
    target: str = "square"
    target_scale: float = 1.0
    target_fill: float = 0.0
    horizon: int = 1
    beam: int = 4
    adapt: bool = False
    adapt_forgetting: float = FORGETTING
    adapt_prior: float = PRIOR
    adapt_reference: str = ""
    norm: float = 2.0
    resolution: int = 32
    pushes: int = 30
    oracle_max_simulated: int = 48
    oracle_proposal: str = "auto"
    model_path: str = ""
    pile: PileParams = field(default_factory=PileParams)
    push_cycle: PushCycle = field(default_factory=PushCycle)
    action_grid: ActionGridSpec = field(default_factory=ActionGridSpec)
    arm: bool = False
    camera: str = "raster"
    arm_cycle: ArmPushCycle = field(default_factory=ArmPushCycle)
    rendered_camera: RenderedCameraSpec = field(default_factory=RenderedCameraSpec)
    plant: str = "pymunk"
    multibody: MultibodyPileConfig = field(default_factory=MultibodyPileConfig)

    RANGES = {
        "seed": SEED,
        "target_scale": Range(0.0, 10.0, lo_open=True),
        "target_fill": Range(0.0, 1.0),
        "horizon": Range(1, 10),
        "beam": Range(1, 1000),
        "adapt_forgetting": Range(0.0, 1.0, lo_open=True),
        "adapt_prior": POSITIVE,
        "resolution": Range(4, 65536),  # in practice the memory check (check_memory) bounds it
        "pushes": Range(0, MAX_PUSHES),
        "oracle_max_simulated": Range(1, 1_000_000),
    }
    INFINITE_OK = ("norm",)

    def validate(self) -> None:
        """Raise ValueError naming the first bad field; run after every YAML load."""
        super().validate()
        if self.model not in MODEL_NAMES:
            raise ValueError(f"unknown foresight model {self.model!r}; available: {', '.join(MODEL_NAMES)}")
        if float(self.norm) not in NORMS:
            raise ValueError(f"scenario.norm must be 1, 2 or inf, got {self.norm!r}")
        if self.oracle_proposal not in ORACLE_PROPOSALS:
            raise ValueError(f"scenario.oracle_proposal must be one of {', '.join(ORACLE_PROPOSALS)}, "
                             f"got {self.oracle_proposal!r}")
        check_plan(self.horizon, self.beam)
        if self.horizon > 1 and self.model == "oracle":
            raise ValueError("scenario.horizon: the oracle plans one push ahead only (its foresight needs the true "
                             "pile state, which a predicted image does not carry); use horizon 1")
        if self.adapt and self.model != "linear":
            raise ValueError(f"scenario.adapt: only the switched-linear model adapts online, not {self.model!r}")
        if self.adapt_reference and not self.adapt:
            raise ValueError("scenario.adapt_reference is scored beside an adapting model: set adapt too")
        if self.adapt_reference and not Path(self.adapt_reference).is_file():
            raise ValueError(f"scenario.adapt_reference: no model file at {self.adapt_reference}")
        self.pile.validate()
        if self.target_fill:
            if self.target_scale != 1.0:
                raise ValueError("scenario.target_fill sizes the target to the pile: leave target_scale at 1")
            self.fitting_scale()  # a built-in shape, and one that fits on the board
        self.push_cycle.validate()
        self.action_grid.validate()
        self.push_cycle.check_fits(max(self.action_grid.lengths))
        if self.plant not in PLANTS:
            raise ValueError(f"scenario.plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        if self.plant == "multibody":
            self.multibody.validate()
        if self.camera not in CAMERAS:
            raise ValueError(f"scenario.camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if self.arm:
            self.arm_cycle.validate()
            self.arm_cycle.check_fits(self.push_cycle, max(self.action_grid.lengths))
        if self.camera == "rendered":
            self.rendered_camera.validate()
        steps = self.push_cycle.period / self.pile.time_step
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(
                f"push_cycle.period ({self.push_cycle.period} s) must be a whole number of "
                f"pile.time_step ({self.pile.time_step} s)"
            )

    def replace(self, **changes) -> "ClosedLoopScenario":
        return dataclasses.replace(self, **changes)

    def check_memory(self, available: int | None = None) -> None:
        """Raise ValueError, with the estimate, if a run of this scenario cannot fit in the
        memory the system has (:mod:`pile_drake.util.resources`)."""
        g = self.action_grid
        actions = g.positions * g.positions * g.headings * len(g.lengths)
        parts = closed_loop_memory(self.resolution, actions, self.model, self.oracle_proposal, self.adapt)
        check_memory(parts, f"a {self.resolution}x{self.resolution} {self.model} run over {actions} actions",
                     "choose a smaller resolution or action grid", available)

    # -- what a run is made of: one place, for the diagram and the Drake-free loop ------
    def make_pile(self) -> tuple[PilePhysics, np.ndarray]:
        """The pile's physics (its piece shapes) and settled initial state, from ``seed``:
        pymunk's, or with ``plant: multibody`` Drake's, from the same shapes and spawn."""
        if self.plant == "multibody":
            from .multibody.physics import MultibodyPilePhysics

            return MultibodyPilePhysics.random(self.pile, self.seed, self.multibody)
        return PilePhysics.random(self.pile, self.seed)

    def make_target(self) -> TargetSet:
        """The target: ``target`` at ``target_scale``, or with ``target_fill`` > 0 the
        shape sized so that this seed's carrots cover that fraction of its area."""
        return make_target(self.target, self.pile.board, self.effective_target_scale())

    def effective_target_scale(self) -> float:
        """The scale the target is drawn at: :meth:`fitting_scale` with ``target_fill``,
        else ``target_scale``."""
        return self.fitting_scale() if self.target_fill else self.target_scale

    def fitting_scale(self) -> float:
        """The scale of ``target`` at which this seed's pile fills ``target_fill`` of it
        (the pieces' own areas: the shapes are drawn from the seed as the pile draws them)."""
        shapes = CarrotShapes.random(self.pile, np.random.default_rng(self.seed))
        return fill_scale(self.target, float(shapes.areas.sum()), self.target_fill, self.pile.board)

    def make_lyapunov(self) -> LyapunovFunction:
        """``V`` of this scenario's target, resolution and norm."""
        return LyapunovFunction(self.make_target(), self.resolution, self.norm)

    def make_actions(self) -> np.ndarray:
        """The controller's action grid, (A, 4)."""
        return self.action_grid.build(self.pile.board)

    def make_adaptation(self, model) -> tuple:
        """``(model to control with, its OnlineAdaptation)``: with ``adapt``, the
        adaptation's own copy of ``model``; else ``model`` itself and None."""
        if not self.adapt:
            return model, None
        reference = None
        if self.adapt_reference:
            reference = make_model("linear", board=self.pile.board, resolution=self.resolution,
                                   model_path=self.adapt_reference)
        adaptation = OnlineAdaptation(model, self.adapt_forgetting, self.adapt_prior, reference)
        return adaptation.model, adaptation

    def make_model(self, physics: PilePhysics):
        """The foresight model ``model`` names (the shipped file, or ``model_path``); the
        oracle simulates ``physics`` with this scenario's push cycle."""
        return make_model(self.model, physics=physics, cycle=self.push_cycle, resolution=self.resolution,
                          oracle_max_simulated=self.oracle_max_simulated, oracle_proposal=self.oracle_proposal,
                          seed=self.seed, model_path=self.model_path or None)


def pile_physics_class(plant: str, multibody: MultibodyPileConfig | None = None):
    """The physics class of ``plant`` (one of :data:`PLANTS`), called with the pile's
    parameters and shapes: what a collection of that plant's pairs steps (the multibody
    pile with ``multibody``'s settings, default the defaults)."""
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    if plant == "multibody":
        from .multibody.physics import MultibodyPilePhysics

        return functools.partial(MultibodyPilePhysics, config=multibody or MultibodyPileConfig())
    return PilePhysics


def collection_engine(config, multibody: MultibodyPileConfig | None = None):
    """Record ``config.plant``'s engine settings in the :class:`CollectConfig` ``config``
    (``multibody``, default the defaults, for the multibody pile) and return the physics
    class that steps it, for :func:`~pile_drake.data.dataset.collect`."""
    if config.plant == "multibody":
        multibody = multibody or MultibodyPileConfig()
        multibody.validate()
        config.engine = multibody.to_dict()
    return pile_physics_class(config.plant, multibody)


def arm_scenario(scenario: "ClosedLoopScenario | None" = None, camera: str = "rendered") -> ClosedLoopScenario:
    """``scenario`` (default: the defaults) with the iiwa executing the pushes, the push
    cycle the arm needs (:func:`~pile_drake.arm.config.arm_push_cycle`) and ``camera``."""
    from .arm.config import arm_push_cycle

    return (scenario or ClosedLoopScenario()).replace(arm=True, camera=camera, push_cycle=arm_push_cycle())


def load_scenario(path=None, data: str | None = None) -> ClosedLoopScenario:
    """Load a scenario from a YAML file (or string); unspecified fields keep defaults.

    Anything wrong with the document (not YAML, empty, not a mapping, an unknown key at
    any depth, a value of the wrong type or out of range) raises ValueError with one line
    naming the file and the key (``scenario.yaml: 'pile.friction' must be in [0, 10], got
    -1.0``), before any work."""
    from pydrake.common.yaml import yaml_load, yaml_load_typed

    where = str(path) if path is not None else "scenario"
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"scenario file {where!r} does not exist" if not p.exists()
                                    else f"scenario file {where!r} is not a file")
        try:
            data = p.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise ValueError(f"{where}: cannot be read as text ({err})") from None
    if not data.strip():
        raise ValueError(f"{where}: the file is empty; a scenario holds ClosedLoopScenario fields, e.g. 'seed: 3'")
    try:
        document = yaml_load(data=data)
    except Exception as err:  # PyYAML's parser and scanner errors, under Drake's loader
        mark = getattr(err, "problem_mark", None)
        problem = getattr(err, "problem", None) or " ".join(str(err).split())
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{where}: not valid YAML: {problem}{at}") from None
    if document is None:
        raise ValueError(f"{where}: the file is empty; a scenario holds ClosedLoopScenario fields, e.g. 'seed: 3'")
    try:
        check_mapping(ClosedLoopScenario, document)
        scenario = yaml_load_typed(schema=ClosedLoopScenario, data=data, retain_map_defaults=True)
        scenario.validate()
    except (ValueError, RuntimeError, TypeError) as err:
        raise ValueError(f"{where}: {err}") from None
    return scenario


def dump_scenario(scenario: ClosedLoopScenario) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario)


def norm_from_cli(text: str) -> float:
    return np.inf if str(text).lower() in ("inf", "infinity") else float(text)
