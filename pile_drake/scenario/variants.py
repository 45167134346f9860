"""The scenario's variants: one field each where a run has alternatives (pusher, camera,
pile physics, planner, adaptation), the first alternative the default, loadable from
YAML with Drake's variant tags (``pusher: !Iiwa {}``). (No ``from __future__ import
annotations``: Drake's YAML loader reads the field types at run time.)"""

import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

from ..arm.config import ArmPushCycle, RenderedCameraSpec, arm_push_cycle
from ..control.planning import check_plan
from ..foresight.switched_linear.adaptation import FORGETTING, PRIOR
from ..multibody.config import MultibodyPileConfig
from ..pile.params import PLANTS
from ..pile.push_cycle import PushCycle
from ..util.config import POSITIVE, Range, Sealed

CAMERAS = ("raster", "rendered")


# -- the variants: one field of the scenario each, the first alternative its default ------
@dataclass
class ScriptedBar(Sealed):
    """The pusher is the scripted bar, moved through ``push_cycle``."""

    push_cycle: PushCycle = field(default_factory=PushCycle)

    def validate(self) -> None:
        super().validate()
        self.push_cycle.validate()


@dataclass
class Iiwa(Sealed):
    """The iiwa executes the pushes: ``push_cycle`` (default the arm's slower one,
    :func:`~pile_drake.arm.config.arm_push_cycle`) and what the arm adds to it, ``arm``."""

    push_cycle: PushCycle = field(default_factory=arm_push_cycle)
    arm: ArmPushCycle = field(default_factory=ArmPushCycle)

    def validate(self) -> None:
        super().validate()
        self.push_cycle.validate()
        self.arm.validate()


@dataclass
class RasterCamera(Sealed):
    """The pile image by area-exact rasterisation of the carrot polygons."""

    kind = "raster"


@dataclass
class RenderedCamera(Sealed, RenderedCameraSpec):
    """A VTK-rendered colour camera (its pose and image, :class:`RenderedCameraSpec`'s
    fields) and ``RgbToPileImage``."""

    kind = "rendered"

    @classmethod
    def of(cls, spec: RenderedCameraSpec) -> "RenderedCamera":
        """The rendered camera of ``spec`` (e.g. :func:`~pile_drake.arm.config.oblique_camera`)."""
        return cls(**{f.name: getattr(spec, f.name) for f in dataclasses.fields(RenderedCameraSpec)})


@dataclass
class PymunkPile(Sealed):
    """The pile's physics is pymunk's (the paper's 2D simulator)."""

    kind = "pymunk"


@dataclass
class MultibodyPile(Sealed, MultibodyPileConfig):
    """The pieces as free bodies in Drake's contact physics (its settings,
    :class:`MultibodyPileConfig`'s fields); the same pile for the same seed."""

    kind = "multibody"


@dataclass
class Greedy(Sealed):
    """The paper's greedy step: the push whose predicted image has the lowest ``V``."""

    horizon = 1  # a greedy step plans one push ahead, a beam of one
    beam = 1


@dataclass
class BeamSearch(Sealed):
    """Plan ``horizon`` pushes ahead by a beam search of width ``beam``
    (:mod:`pile_drake.control.planning`); the first push of the best plan is executed."""

    horizon: int = 2
    beam: int = 4

    RANGES = {"horizon": Range(1, 10), "beam": Range(1, 1000)}

    def validate(self) -> None:
        super().validate()
        check_plan(self.horizon, self.beam)


@dataclass
class NoAdaptation(Sealed):
    """The model stays as it was loaded."""


@dataclass
class RlsAdaptation(Sealed):
    """The switched-linear model learns from every push it executes by recursive least
    squares (:mod:`pile_drake.foresight.switched_linear.adaptation`): forgetting factor
    ``forgetting``, prior covariance ``prior``; ``reference``, a switched-linear model
    file scored on the same pushes beside it and never used to control (the report's
    bound: the same fit made on the pile's own pairs)."""

    forgetting: float = FORGETTING
    prior: float = PRIOR
    reference: str = ""

    RANGES = {"forgetting": Range(0.0, 1.0, lo_open=True), "prior": POSITIVE}

    def validate(self) -> None:
        super().validate()
        if self.reference and not Path(self.reference).is_file():
            raise ValueError(f"scenario.adaptation.reference: no model file at {self.reference}")


# typing.Union, as Drake's YAML loader documents its variants (util.config.variant_options reads them)
Pusher = typing.Union[ScriptedBar, Iiwa]  # noqa: UP007
Camera = typing.Union[RasterCamera, RenderedCamera]  # noqa: UP007
Plant = typing.Union[PymunkPile, MultibodyPile]  # noqa: UP007
Planner = typing.Union[Greedy, BeamSearch]  # noqa: UP007
Adaptation = typing.Union[NoAdaptation, RlsAdaptation]  # noqa: UP007


def planner_of(horizon: int, beam: int = BeamSearch.beam):
    """The planner of a horizon and a beam (both checked): greedy for horizon 1."""
    planner = BeamSearch(horizon=horizon, beam=beam)
    return Greedy() if planner.horizon == 1 else planner


def camera_named(name: str, current=None):
    """The camera variant of ``name`` (``raster``, ``rendered``): ``current`` if it is that
    one already (a rendered camera keeps its pose), else the variant's defaults."""
    if name not in CAMERAS:
        raise ValueError(f"scenario.camera must be one of {', '.join(CAMERAS)}, got {name!r}")
    kind = RenderedCamera if name == "rendered" else RasterCamera
    return current if isinstance(current, kind) else kind()


def plant_named(name: str, current=None):
    """The pile physics variant of ``name`` (one of :data:`PLANTS`): ``current`` if it is
    that one already (the multibody pile keeps its settings), else the defaults."""
    if name not in PLANTS:
        raise ValueError(f"scenario.plant must be one of {', '.join(PLANTS)}, got {name!r}")
    kind = MultibodyPile if name == "multibody" else PymunkPile
    return current if isinstance(current, kind) else kind()
