"""The flags that override a scenario (``run``, ``sweep``, ``demo``, ``robot-sim``): one
table, applied to the scenario's fields before it is built, so that the scenario is built
(and validated) once, whatever the flags."""

from __future__ import annotations


def _field(name, convert=lambda v: v):
    return lambda fields, value: {name: convert(value)}


def _arm(fields, value):
    from ..scenario import Iiwa

    # The arm's push cycle (slower approach, retreat) unless the YAML set the arm up.
    return {} if isinstance(fields["pusher"], Iiwa) else {"pusher": Iiwa()}


def _camera(fields, value):
    from ..scenario import camera_named

    return {"camera": camera_named(value, fields["camera"])}


def _plant(fields, value):
    from ..scenario import plant_named

    return {"plant": plant_named(value, fields["plant"])}


def _carrots(fields, value):
    import dataclasses

    return {"pile": dataclasses.replace(fields["pile"], count=value)}


def _horizon(fields, value):
    from ..scenario import BeamSearch, planner_of

    planner = fields["planner"]
    return {"planner": planner_of(value, planner.beam if isinstance(planner, BeamSearch) else BeamSearch.beam)}


def _beam(fields, value):
    from ..scenario import planner_of

    return {"planner": planner_of(fields["planner"].horizon, value)}


def _adapt(fields, value):
    from ..scenario import RlsAdaptation

    return {} if isinstance(fields["adaptation"], RlsAdaptation) else {"adaptation": RlsAdaptation()}


def _norm(value):
    from ..scenario import norm_from_cli

    return norm_from_cli(value)


#: The flags of ``run``, ``sweep`` and ``robot-sim`` that override the scenario (the YAML's or
#: the defaults), in the order they apply: flag -> a function of the scenario's fields (a
#: dict, the overrides before it applied) and the flag's value, returning the fields it
#: sets. A flag left out (None, or False for a switch) changes nothing.
SCENARIO_FLAGS = {
    "arm": _arm,
    "camera": _camera,
    "plant": _plant,
    "model": _field("model"),
    "target": _field("target"),
    "carrots": _carrots,
    "pushes": _field("pushes"),
    "seed": _field("seed"),
    "resolution": _field("resolution"),
    "norm": _field("norm", _norm),
    "oracle_subset": _field("oracle_max_simulated"),
    "oracle_proposal": _field("oracle_proposal"),
    "model_path": _field("model_path"),
    "target_fill": _field("target_fill"),
    "horizon": _horizon,
    "beam": _beam,
    "adapt": _adapt,
}


def scenario_with_flags(scenario, flags: dict):
    """``scenario`` with the flags ``flags`` (flag -> value, :data:`SCENARIO_FLAGS`) applied
    to its fields, built (and so validated) once."""
    import dataclasses

    fields = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)}
    for flag, override in SCENARIO_FLAGS.items():
        value = flags.get(flag)
        if value is None or value is False:
            continue
        fields.update(override(fields, value))
    return type(scenario)(**fields)
