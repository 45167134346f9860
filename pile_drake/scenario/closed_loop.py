"""The closed loop's scenario, :class:`ClosedLoopScenario`: typed, validated once when built
and immutable after; and its flat form, the sweep workers' job and the report's cache key.
(No ``from __future__ import annotations``: Drake's YAML loader reads the field types.)"""

import dataclasses
import typing
from dataclasses import dataclass, field

import numpy as np

from ..arm.config import ArmPushCycle, RenderedCameraSpec
from ..foresight.registry import MODEL_NAMES, ORACLE_PROPOSALS
from ..foresight.switched_linear.adaptation import FORGETTING, PRIOR
from ..multibody.config import MultibodyPileConfig
from ..pile.actions import ActionGridSpec
from ..pile.params import PLANTS, PileParams
from ..pile.push_cycle import PushCycle
from ..pile.shapes import CarrotShapes
from ..task.targets import NORMS, fill_scale
from ..util.config import SEED, Range, Sealed, Validated
from ..util.resources import check_memory, closed_loop_memory
from .variants import (
    CAMERAS,
    Adaptation,
    BeamSearch,
    Camera,
    Greedy,
    Iiwa,
    MultibodyPile,
    NoAdaptation,
    Planner,
    Plant,
    Pusher,
    PymunkPile,
    RasterCamera,
    RenderedCamera,
    RlsAdaptation,
    ScriptedBar,
    camera_named,
    planner_of,
)

# Pushes a run may ask for: a run of 20,000 was measured with flat memory; a day of pushes
# at the 4 s period is 21,600.
MAX_PUSHES = 100_000


@dataclass
class ClosedLoopScenario(Sealed):
    """Everything that defines one closed-loop run; immutable once built (validated when
    built: change one with ``dataclasses.replace`` or :meth:`replace`).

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

    The alternatives are variants (YAML tags; the first is the default): ``pusher``
    :class:`ScriptedBar` | :class:`Iiwa`; ``camera`` :class:`RasterCamera` |
    :class:`RenderedCamera`; ``plant`` (the pile's physics) :class:`PymunkPile` |
    :class:`MultibodyPile`; ``planner`` :class:`Greedy` | :class:`BeamSearch`;
    ``adaptation`` :class:`NoAdaptation` | :class:`RlsAdaptation`. In YAML::

        pusher: !Iiwa {push_cycle: {period: 6.0}}
        camera: !RenderedCamera {eye: [0.75, 0.1, 0.65], fov_y: 0.8}
        plant: !MultibodyPile {substeps: 2}
        planner: !BeamSearch {horizon: 2, beam: 4}
        adaptation: !RlsAdaptation {}
    """

    seed: int = 0
    model: str = "linear"
    target: str = "square"
    target_scale: float = 1.0
    target_fill: float = 0.0
    norm: float = 2.0
    resolution: int = 32
    pushes: int = 30
    oracle_max_simulated: int = 48
    oracle_proposal: str = "auto"
    model_path: str = ""
    pile: PileParams = field(default_factory=PileParams)
    action_grid: ActionGridSpec = field(default_factory=ActionGridSpec)
    pusher: Pusher = field(default_factory=ScriptedBar)
    camera: Camera = field(default_factory=RasterCamera)
    plant: Plant = field(default_factory=PymunkPile)
    planner: Planner = field(default_factory=Greedy)
    adaptation: Adaptation = field(default_factory=NoAdaptation)

    RANGES = {
        "seed": SEED,
        "target_scale": Range(0.0, 10.0, lo_open=True),
        "target_fill": Range(0.0, 1.0),
        "resolution": Range(4, 65536),  # in practice the memory check (check_memory) bounds it
        "pushes": Range(0, MAX_PUSHES),
        "oracle_max_simulated": Range(1, 1_000_000),
    }
    INFINITE_OK = ("norm",)

    def validate(self) -> None:
        """Raise ValueError naming the first bad field; construction runs it (and the
        loader, once the fields are filled)."""
        super().validate()
        for name, kind in (
            ("pusher", Pusher),
            ("camera", Camera),
            ("plant", Plant),
            ("planner", Planner),
            ("adaptation", Adaptation),
        ):
            options = typing.get_args(kind)
            if not isinstance(getattr(self, name), options):
                raise ValueError(
                    f"scenario.{name} must be one of {', '.join(o.__name__ for o in options)}, "
                    f"got {getattr(self, name)!r}"[:300]
                )
            getattr(self, name).validate()
        if self.model not in MODEL_NAMES:
            raise ValueError(f"unknown foresight model {self.model!r}; available: {', '.join(MODEL_NAMES)}")
        if float(self.norm) not in NORMS:
            raise ValueError(f"scenario.norm must be 1, 2 or inf, got {self.norm!r}")
        if self.oracle_proposal not in ORACLE_PROPOSALS:
            raise ValueError(
                f"scenario.oracle_proposal must be one of {', '.join(ORACLE_PROPOSALS)}, got {self.oracle_proposal!r}"
            )
        if self.planner.horizon > 1 and self.model == "oracle":
            raise ValueError(
                "scenario.planner: the oracle plans one push ahead only (its foresight needs the true "
                "pile state, which a predicted image does not carry); use horizon 1"
            )
        if isinstance(self.adaptation, RlsAdaptation) and self.model != "linear":
            raise ValueError(f"scenario.adaptation: only the switched-linear model adapts online, not {self.model!r}")
        self.pile.validate()
        if self.target_fill:
            if self.target_scale != 1.0:
                raise ValueError("scenario.target_fill sizes the target to the pile: leave target_scale at 1")
            # a built-in shape, and one that fits on the board
            shapes = CarrotShapes.random(self.pile, np.random.default_rng(self.seed))
            fill_scale(self.target, float(shapes.areas.sum()), self.target_fill, self.pile.board)
        self.action_grid.validate()
        self.push_cycle.check_fits(max(self.action_grid.lengths))
        if isinstance(self.pusher, Iiwa):
            self.pusher.arm.check_fits(self.push_cycle, max(self.action_grid.lengths))
        steps = self.push_cycle.period / self.pile.time_step
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(
                f"push_cycle.period ({self.push_cycle.period} s) must be a whole number of "
                f"pile.time_step ({self.pile.time_step} s)"
            )

    # -- read-only views of the variants ---------------------------------------------------
    @property
    def push_cycle(self) -> PushCycle:
        """The pusher's push cycle (the scripted bar's or the arm's)."""
        return self.pusher.push_cycle

    @property
    def uses_arm(self) -> bool:
        return isinstance(self.pusher, Iiwa)

    @property
    def adapts(self) -> bool:
        return isinstance(self.adaptation, RlsAdaptation)

    def replace(self, **changes) -> "ClosedLoopScenario":
        """``dataclasses.replace``: a new scenario, validated."""
        return dataclasses.replace(self, **changes)

    def check_memory(self, available: int | None = None) -> None:
        """Raise ValueError, with the estimate, if a run of this scenario cannot fit in the
        memory the system has (:mod:`pile_drake.util.resources`)."""
        g = self.action_grid
        actions = g.positions * g.positions * g.headings * len(g.lengths)
        parts = closed_loop_memory(self.resolution, actions, self.model, self.oracle_proposal, self.adapts)
        check_memory(
            parts,
            f"a {self.resolution}x{self.resolution} {self.model} run over {actions} actions",
            "choose a smaller resolution or action grid",
            available,
        )

    def to_dict(self) -> dict:
        """The flat form, :func:`flat_scenario_dict`."""
        return flat_scenario_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "ClosedLoopScenario":
        """From the flat form, :func:`scenario_from_flat_dict`."""
        return scenario_from_flat_dict(data)


# -- the flat form: worker jobs and the report's cache key ----------------------------------
#: the flat form's fields, in order (the scenario's fields before the variants)
FLAT_FIELDS = (
    "seed",
    "model",
    "target",
    "target_scale",
    "target_fill",
    "horizon",
    "beam",
    "adapt",
    "adapt_forgetting",
    "adapt_prior",
    "adapt_reference",
    "norm",
    "resolution",
    "pushes",
    "oracle_max_simulated",
    "oracle_proposal",
    "model_path",
    "pile",
    "push_cycle",
    "action_grid",
    "arm",
    "camera",
    "arm_cycle",
    "rendered_camera",
    "plant",
    "multibody",
)
_PLAIN = (
    "seed",
    "model",
    "target",
    "target_scale",
    "target_fill",
    "norm",
    "resolution",
    "pushes",
    "oracle_max_simulated",
    "oracle_proposal",
    "model_path",
)


def config_fields(config, cls) -> dict:
    return {f.name: dataclasses.asdict(config)[f.name] for f in dataclasses.fields(cls)}


def flat_scenario_dict(scenario: ClosedLoopScenario) -> dict:
    """The scenario as one flat dict of plain values: the shape the scenario had before
    it was typed (``horizon``, ``beam``, ``adapt``, ``adapt_*``, ``arm``, ``camera``,
    ``plant`` as plain fields; ``push_cycle``, ``arm_cycle``, ``rendered_camera`` and
    ``multibody`` always present, the defaults where their variant is not chosen).

    This is the format of a sweep worker's job (:func:`scenario_from_flat_dict` reads it
    back) and what the report's kept-run cache key is made from
    (:func:`pile_drake.report.cached_runs.run_key`, stored in every kept run): keep it
    unchanged, or the kept runs run again."""
    p, a = scenario.planner, scenario.adaptation
    rls = isinstance(a, RlsAdaptation)
    out = {name: getattr(scenario, name) for name in _PLAIN}
    out.update(
        {
            "horizon": p.horizon,
            "beam": p.beam if isinstance(p, BeamSearch) else BeamSearch.beam,
            "adapt": rls,
            "adapt_forgetting": a.forgetting if rls else FORGETTING,
            "adapt_prior": a.prior if rls else PRIOR,
            "adapt_reference": a.reference if rls else "",
            "pile": dataclasses.asdict(scenario.pile),
            "push_cycle": dataclasses.asdict(scenario.push_cycle),
            "action_grid": dataclasses.asdict(scenario.action_grid),
            "arm": scenario.uses_arm,
            "camera": scenario.camera.kind,
            "arm_cycle": dataclasses.asdict(scenario.pusher.arm if scenario.uses_arm else ArmPushCycle()),
            "rendered_camera": config_fields(
                scenario.camera if isinstance(scenario.camera, RenderedCamera) else RenderedCameraSpec(),
                RenderedCameraSpec,
            ),
            "plant": scenario.plant.kind,
            "multibody": config_fields(
                scenario.plant if isinstance(scenario.plant, MultibodyPile) else MultibodyPileConfig(),
                MultibodyPileConfig,
            ),
        }
    )
    return {name: out[name] for name in FLAT_FIELDS}


def _config(cls, value):
    """``cls`` of a flat form's nested value (a dict of its fields, or a configuration)."""
    if isinstance(value, Validated):
        value = dataclasses.asdict(value)
    return cls.from_dict(value)


def scenario_from_flat_dict(data: dict) -> ClosedLoopScenario:
    """The scenario of :func:`flat_scenario_dict`'s form (keys left out keep their
    defaults; nested values as dicts or configurations), built and validated once. An
    unknown key, or a value no variant means, raises ValueError naming it."""
    if not isinstance(data, dict):
        raise ValueError(f"ClosedLoopScenario must be a mapping of its fields, got {data!r}")
    unknown = sorted(set(data) - set(FLAT_FIELDS))
    if unknown:
        raise ValueError(f"ClosedLoopScenario has no field {', '.join(map(repr, unknown))}")
    d = {**flat_scenario_dict(ClosedLoopScenario()), **data}
    plant, camera = d["plant"], d["camera"]
    if plant not in PLANTS:
        raise ValueError(f"scenario.plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    if camera not in CAMERAS:
        raise ValueError(f"scenario.camera must be one of {', '.join(CAMERAS)}, got {camera!r}")
    if d["adapt_reference"] and not d["adapt"]:
        raise ValueError("scenario.adapt_reference is scored beside an adapting model: set adapt too")
    push_cycle = _config(PushCycle, d["push_cycle"])
    pusher = (
        Iiwa(push_cycle=push_cycle, arm=_config(ArmPushCycle, d["arm_cycle"]))
        if d["arm"]
        else ScriptedBar(push_cycle=push_cycle)
    )
    spec, mb = d["rendered_camera"], d["multibody"]
    return ClosedLoopScenario(
        **{name: d[name] for name in _PLAIN},
        pile=_config(PileParams, d["pile"]),
        action_grid=_config(ActionGridSpec, d["action_grid"]),
        pusher=pusher,
        camera=_config(RenderedCamera, spec) if camera == "rendered" else RasterCamera(),
        plant=_config(MultibodyPile, mb) if plant == "multibody" else PymunkPile(),
        planner=planner_of(d["horizon"], d["beam"]),
        adaptation=(
            RlsAdaptation(d["adapt_forgetting"], d["adapt_prior"], d["adapt_reference"])
            if d["adapt"]
            else NoAdaptation()
        ),
    )


def arm_scenario(scenario: "ClosedLoopScenario | None" = None, camera: str = "rendered") -> ClosedLoopScenario:
    """``scenario`` (default: the defaults) with the iiwa executing the pushes, the push
    cycle the arm needs (:func:`~pile_drake.arm.config.arm_push_cycle`) and ``camera``
    (``raster`` or ``rendered``: the scenario's rendered camera if it has one)."""
    scenario = scenario or ClosedLoopScenario()
    arm = scenario.pusher.arm if scenario.uses_arm else ArmPushCycle()
    return scenario.replace(pusher=Iiwa(arm=arm), camera=camera_named(camera, scenario.camera))


def norm_from_cli(text: str) -> float:
    return np.inf if str(text).lower() in ("inf", "infinity") else float(text)
