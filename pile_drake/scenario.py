"""The scenario of a closed loop: typed, immutable configuration dataclasses, loadable
from YAML with Drake's ``yaml_load_typed`` (the alternatives as variant tags, ``pusher:
!Iiwa {}``). (No ``from __future__ import annotations`` here: Drake's YAML loader reads
the field types at run time.) Importing this module does not import Drake, so sweep
workers can build scenarios; only the YAML loaders do. What a scenario builds (its pile,
target, model, ...) is :mod:`pile_drake.scenario_parts`'s."""

import dataclasses
import functools
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .arm.config import ArmPushCycle, RenderedCameraSpec, arm_push_cycle
from .pile.actions import ActionGridSpec
from .util.config import POSITIVE, SEED, Range, Sealed, Validated, check_mapping, filling, seal
from .control.planning import check_plan
from .pile.params import PLANTS, PileParams
from .pile.shapes import CarrotShapes
from .pile.pymunk_engine import PilePhysics
from .util.resources import check_memory, closed_loop_memory
from .pile.push_cycle import PushCycle
from .task.targets import NORMS, fill_scale
from .foresight.switched_linear.adaptation import FORGETTING, PRIOR
from .foresight.registry import MODEL_NAMES, ORACLE_PROPOSALS
from .multibody.config import MultibodyPileConfig


CAMERAS = ("raster", "rendered")

# Pushes a run may ask for: a run of 20,000 was measured with flat memory; a day of pushes
# at the 4 s period is 21,600.
MAX_PUSHES = 100_000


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
        for name, kind in (("pusher", Pusher), ("camera", Camera), ("plant", Plant), ("planner", Planner),
                           ("adaptation", Adaptation)):
            options = typing.get_args(kind)
            if not isinstance(getattr(self, name), options):
                raise ValueError(f"scenario.{name} must be one of {', '.join(o.__name__ for o in options)}, "
                                 f"got {getattr(self, name)!r}"[:300])
            getattr(self, name).validate()
        if self.model not in MODEL_NAMES:
            raise ValueError(f"unknown foresight model {self.model!r}; available: {', '.join(MODEL_NAMES)}")
        if float(self.norm) not in NORMS:
            raise ValueError(f"scenario.norm must be 1, 2 or inf, got {self.norm!r}")
        if self.oracle_proposal not in ORACLE_PROPOSALS:
            raise ValueError(f"scenario.oracle_proposal must be one of {', '.join(ORACLE_PROPOSALS)}, "
                             f"got {self.oracle_proposal!r}")
        if self.planner.horizon > 1 and self.model == "oracle":
            raise ValueError("scenario.planner: the oracle plans one push ahead only (its foresight needs the true "
                             "pile state, which a predicted image does not carry); use horizon 1")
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
        check_memory(parts, f"a {self.resolution}x{self.resolution} {self.model} run over {actions} actions",
                     "choose a smaller resolution or action grid", available)

    def to_dict(self) -> dict:
        """The flat form, :func:`flat_scenario_dict`."""
        return flat_scenario_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "ClosedLoopScenario":
        """From the flat form, :func:`scenario_from_flat_dict`."""
        return scenario_from_flat_dict(data)


# -- the flat form: worker jobs and the report's cache key ----------------------------------
#: the flat form's fields, in order (the scenario's fields before the variants)
FLAT_FIELDS = ("seed", "model", "target", "target_scale", "target_fill", "horizon", "beam", "adapt",
               "adapt_forgetting", "adapt_prior", "adapt_reference", "norm", "resolution", "pushes",
               "oracle_max_simulated", "oracle_proposal", "model_path", "pile", "push_cycle", "action_grid", "arm",
               "camera", "arm_cycle", "rendered_camera", "plant", "multibody")
_PLAIN = ("seed", "model", "target", "target_scale", "target_fill", "norm", "resolution", "pushes",
          "oracle_max_simulated", "oracle_proposal", "model_path")


def _fields_of(config, cls) -> dict:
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
    out.update({
        "horizon": p.horizon, "beam": p.beam if isinstance(p, BeamSearch) else BeamSearch.beam,
        "adapt": rls, "adapt_forgetting": a.forgetting if rls else FORGETTING,
        "adapt_prior": a.prior if rls else PRIOR, "adapt_reference": a.reference if rls else "",
        "pile": dataclasses.asdict(scenario.pile), "push_cycle": dataclasses.asdict(scenario.push_cycle),
        "action_grid": dataclasses.asdict(scenario.action_grid), "arm": scenario.uses_arm,
        "camera": scenario.camera.kind,
        "arm_cycle": dataclasses.asdict(scenario.pusher.arm if scenario.uses_arm else ArmPushCycle()),
        "rendered_camera": _fields_of(scenario.camera if isinstance(scenario.camera, RenderedCamera)
                                      else RenderedCameraSpec(), RenderedCameraSpec),
        "plant": scenario.plant.kind,
        "multibody": _fields_of(scenario.plant if isinstance(scenario.plant, MultibodyPile)
                                else MultibodyPileConfig(), MultibodyPileConfig),
    })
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
    pusher = (Iiwa(push_cycle=push_cycle, arm=_config(ArmPushCycle, d["arm_cycle"])) if d["arm"]
              else ScriptedBar(push_cycle=push_cycle))
    spec, mb = d["rendered_camera"], d["multibody"]
    return ClosedLoopScenario(
        **{name: d[name] for name in _PLAIN},
        pile=_config(PileParams, d["pile"]), action_grid=_config(ActionGridSpec, d["action_grid"]),
        pusher=pusher,
        camera=_config(RenderedCamera, spec) if camera == "rendered" else RasterCamera(),
        plant=_config(MultibodyPile, mb) if plant == "multibody" else PymunkPile(),
        planner=planner_of(d["horizon"], d["beam"]),
        adaptation=(RlsAdaptation(d["adapt_forgetting"], d["adapt_prior"], d["adapt_reference"]) if d["adapt"]
                    else NoAdaptation()))


def planner_of(horizon: int, beam: int = BeamSearch.beam):
    """The planner of a horizon and a beam (both checked): greedy for horizon 1."""
    planner = BeamSearch(horizon=horizon, beam=beam)
    return Greedy() if planner.horizon == 1 else planner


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
        if isinstance(multibody, MultibodyPile):  # a scenario's: the engine record keeps its plain form
            multibody = MultibodyPileConfig.from_dict(_fields_of(multibody, MultibodyPileConfig))
        multibody.validate()
        config.engine = multibody.to_dict()
    return pile_physics_class(config.plant, multibody)


def arm_scenario(scenario: "ClosedLoopScenario | None" = None, camera: str = "rendered") -> ClosedLoopScenario:
    """``scenario`` (default: the defaults) with the iiwa executing the pushes, the push
    cycle the arm needs (:func:`~pile_drake.arm.config.arm_push_cycle`) and ``camera``
    (``raster`` or ``rendered``: the scenario's rendered camera if it has one)."""
    scenario = scenario or ClosedLoopScenario()
    arm = scenario.pusher.arm if scenario.uses_arm else ArmPushCycle()
    return scenario.replace(pusher=Iiwa(arm=arm), camera=camera_named(camera, scenario.camera))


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


#: the flat keys of the scenario before it was typed, and how each is written now
OLD_KEYS = {
    "arm": "'arm' is now 'pusher: !Iiwa {}'",
    "arm_cycle": "'arm_cycle' is now 'pusher: !Iiwa {arm: {...}}'",
    "push_cycle": "'push_cycle' is now 'pusher: {push_cycle: {...}}' (with the arm 'pusher: !Iiwa {push_cycle: "
                  "{...}}')",
    "rendered_camera": "'rendered_camera' is now 'camera: !RenderedCamera {...}'",
    "multibody": "'multibody' is now 'plant: !MultibodyPile {...}'",
    "horizon": "'horizon' is now 'planner: !BeamSearch {horizon: 2, beam: 4}'",
    "beam": "'beam' is now 'planner: !BeamSearch {horizon: 2, beam: 4}'",
    "adapt": "'adapt' is now 'adaptation: !RlsAdaptation {}'",
    "adapt_forgetting": "'adapt_forgetting' is now 'adaptation: !RlsAdaptation {forgetting: ...}'",
    "adapt_prior": "'adapt_prior' is now 'adaptation: !RlsAdaptation {prior: ...}'",
    "adapt_reference": "'adapt_reference' is now 'adaptation: !RlsAdaptation {reference: ...}'",
}
_OLD_NAMES = {"camera": ("raster", "rendered", "Camera", CAMERAS), "plant": ("pymunk", "multibody", "Pile", PLANTS)}


def check_old_keys(document) -> None:
    """Raise ValueError, one line saying how it is written now, for a key of the flat
    scenario (``arm: true``, ``camera: rendered``, ``horizon: 2``, ...)."""
    if not isinstance(document, dict):
        return
    for key in document:
        if key in OLD_KEYS:
            raise ValueError(OLD_KEYS[key])
    for key, (first, second, suffix, names) in _OLD_NAMES.items():
        value = document.get(key)
        if isinstance(value, str):
            tag = f"!{value.capitalize()}{suffix}"
            if value in names:
                raise ValueError(f"'{key}: {value}' is now '{key}: {tag} {{}}'")
            raise ValueError(f"scenario.{key} must be one of {', '.join(names)}, got {value!r} (written "
                             f"'{key}: !{first.capitalize()}{suffix} {{}}' or '{key}: !{second.capitalize()}{suffix} "
                             f"{{}}')")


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
        check_old_keys(document)
        check_mapping(ClosedLoopScenario, document)
        with filling():  # the loader sets the fields after it builds each object
            scenario = yaml_load_typed(schema=ClosedLoopScenario, data=data, retain_map_defaults=True)
        scenario.validate()
        seal(scenario)
    except (ValueError, RuntimeError, TypeError) as err:
        raise ValueError(f"{where}: {err}") from None
    return scenario


def dump_scenario(scenario: ClosedLoopScenario) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario)


def norm_from_cli(text: str) -> float:
    return np.inf if str(text).lower() in ("inf", "infinity") else float(text)
