"""The scenario of a closed loop: typed, immutable configuration dataclasses, loadable
from YAML with Drake's ``yaml_load_typed`` (the alternatives as variant tags, ``pusher:
!Iiwa {}``). Importing it does not import Drake, so sweep workers can build scenarios;
only the YAML loaders do. What a scenario builds (its pile, target, model, ...) is
:mod:`pile_drake.scenario_parts`'s.

- :mod:`.variants`: the alternatives (pusher, camera, pile physics, planner, adaptation);
- :mod:`.closed_loop`: :class:`ClosedLoopScenario` and its flat form (worker jobs, the
  report's cache key);
- :mod:`.engines`: the physics class a data collection steps;
- :mod:`.yaml_io`: loading and dumping YAML.
"""

from .closed_loop import (
    FLAT_FIELDS,
    MAX_PUSHES,
    ClosedLoopScenario,
    arm_scenario,
    flat_scenario_dict,
    norm_from_cli,
    scenario_from_flat_dict,
)
from .engines import collection_engine, pile_physics_class
from .variants import (
    CAMERAS,
    BeamSearch,
    Greedy,
    Iiwa,
    MultibodyPile,
    NoAdaptation,
    PymunkPile,
    RasterCamera,
    RenderedCamera,
    RlsAdaptation,
    ScriptedBar,
    camera_named,
    planner_of,
    plant_named,
)
from .yaml_io import OLD_KEYS, check_old_keys, dump_scenario, load_scenario

__all__ = [
    "CAMERAS",
    "FLAT_FIELDS",
    "MAX_PUSHES",
    "OLD_KEYS",
    "BeamSearch",
    "ClosedLoopScenario",
    "Greedy",
    "Iiwa",
    "MultibodyPile",
    "NoAdaptation",
    "PymunkPile",
    "RasterCamera",
    "RenderedCamera",
    "RlsAdaptation",
    "ScriptedBar",
    "arm_scenario",
    "camera_named",
    "check_old_keys",
    "collection_engine",
    "dump_scenario",
    "flat_scenario_dict",
    "load_scenario",
    "norm_from_cli",
    "pile_physics_class",
    "plant_named",
    "planner_of",
    "scenario_from_flat_dict",
]
