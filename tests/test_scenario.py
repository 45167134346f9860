"""The scenario: YAML files that are wrong in any way stop with one line naming the file
and the key; what a scenario builds."""

import dataclasses

import numpy as np
import pytest

from pile_drake import scenario_parts as parts
from pile_drake.arm.config import ArmPushCycle, arm_push_cycle
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.scenario import (
    BeamSearch,
    ClosedLoopScenario,
    Greedy,
    Iiwa,
    MultibodyPile,
    NoAdaptation,
    PymunkPile,
    RasterCamera,
    RenderedCamera,
    RlsAdaptation,
    ScriptedBar,
    flat_scenario_dict,
    load_scenario,
    scenario_from_flat_dict,
)


@pytest.mark.parametrize(
    "text, message",
    [
        ("pile: {friction: -1}\n", r"'pile.friction' must be in \[0, 10\], got -1"),
        ("pile: {friction: .nan}\n", "'pile.friction' must be finite"),
        ("pile: {solver_iterations: 0}\n", "'pile.solver_iterations' must be in"),
        ("pile: {max_settle_time: -1}\n", "'pile.max_settle_time' must be in"),
        ("bogus: 1\n", "unknown key 'bogus'"),
        ("pile: {bogus: 2}\n", "unknown key 'pile.bogus'"),
        ("action_grid: {lengths: [0.1], extra: 1}\n", "unknown key 'action_grid.extra'"),
        ("pushes: 2.5\n", "'pushes' must be an integer, got 2.5"),
        ("seed: three\n", "'seed' must be an integer, got 'three'"),
        ("pushes: true\n", "'pushes' must be an integer, got True"),
        ("pile: [1, 2\n", "not valid YAML: .* at line"),
        ("", "the file is empty"),
        ("# nothing but a comment\n", "the file is empty"),
        ("- 1\n- 2\n", "the document must be a mapping"),
        ("pile: 3\n", "pile must be a mapping of PileParams fields"),
        ("action_grid: {lengths: 0.1}\n", "'action_grid.lengths' must be a list"),
        ("model: hexagon\n", "unknown foresight model 'hexagon'"),
        ("pusher: {push_cycle: {period: 1.0}}\n", "push period of at least"),
        ("pusher: !Iiwa {arm: {home: [0, 0]}}\n", "home must be 3 numbers"),
        ("planner: !Dijkstra {}\n", "'planner' is !Greedy or !BeamSearch, not !Dijkstra"),
        ("planner: !BeamSearch {depth: 2}\n", "unknown key 'planner.depth'"),
        ("planner: !BeamSearch {horizon: 0}\n", r"'planner.horizon' must be in \[1, 10\]"),
        ("model: oracle\nplanner: !BeamSearch {}\n", "the oracle plans one push ahead only"),
        ("pushes: 1\npushes: 7\n", "key 'pushes' is given twice, at lines 1 and 2; keep one"),
        ("pile:\n  count: 5\n  count: 6\n", "key 'count' is given twice, at lines 2 and 3"),
        ("a: &x [1, 2]\nb: *x\n", r"anchors and aliases \(&name, \*name\) are not allowed"),
        # a billion laughs in 450 bytes: refused from the node graph, never expanded
        (
            "pushes: 1\nl0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
            + "".join(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 9)),
            "anchors and aliases",
        ),
        # found by tests/test_cli_properties.py: a newline in a key kept the message from being
        # one line; a key that is not a string was "not valid YAML: 'int' object has no attribute
        # 'startswith'"; a top-level '_key' or tag was dropped unseen; deep nesting raised
        # RecursionError (a traceback); a variant of no fields was "has the fields )"
        ('"pu\\nshes": 1\n', r"unknown key 'pu\\nshes'"),
        ('pile: {"fr\\niction": 0.5}\n', r"unknown key 'pile.fr\\niction'"),
        ("1: 2\n", r"unknown key '1' \(ClosedLoopScenario has the fields"),
        ("~: 1\n", "unknown key 'None'"),
        ("_pushes: 3\n", "unknown key '_pushes'"),
        ("!Iiwa {seed: 3}\n", "a scenario is an untagged mapping of ClosedLoopScenario fields, not !Iiwa"),
        ("pile: " + "[" * 2000 + "]" * 2000 + "\n", "nested too deeply to read"),
        ("adaptation: {forgetting: 0.5}\n", r"unknown key 'adaptation.forgetting' \(NoAdaptation has no fields\)"),
    ],
)
def test_a_bad_scenario_file_is_one_line_naming_the_file_and_the_key(tmp_path, text, message):
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)


def test_missing_files_and_folders_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_scenario(tmp_path / "nothing.yaml")
    with pytest.raises(FileNotFoundError, match="is not a file"):
        load_scenario(tmp_path)


def test_a_good_file_loads_with_defaults_kept(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("seed: 3\ntarget: L\nnorm: .inf\npile: {count: 150, friction: 0.5}\n")
    sc = load_scenario(path)
    assert (sc.seed, sc.target, sc.pile.count, sc.pile.friction) == (3, "L", 150, 0.5)
    assert np.isinf(sc.norm) and sc.pushes == ClosedLoopScenario().pushes


def test_the_default_model_is_the_shipped_linear_one():
    assert ClosedLoopScenario().model == "linear"


def test_a_scenario_builds_its_pile_target_grid_and_model():
    sc = ClosedLoopScenario(seed=3, target="ring", pushes=1, pile=PileParams(count=20))
    physics, state = parts.make_pile(sc)
    again = parts.make_pile(sc)[1]
    assert np.array_equal(state, again) and physics.params.count == 20
    assert parts.make_lyapunov(sc).target.name == "ring" and parts.make_actions(sc).shape == (3240, 4)
    assert parts.make_model(sc, physics).name == "linear"
    assert parts.make_model(sc.replace(model="oracle"), physics).physics is physics


def test_the_variants_load_from_tagged_yaml_the_first_without_a_tag():
    sc = load_scenario(
        data="""
pusher: !Iiwa {push_cycle: {period: 7.0}, arm: {retreat_time: 1.0}}
camera: !RenderedCamera {eye: [0.75, 0.1, 0.65], fov_y: 0.8}
plant: !MultibodyPile {substeps: 2}
planner: !BeamSearch {horizon: 3}
adaptation: !RlsAdaptation {forgetting: 0.95}
"""
    )
    assert isinstance(sc.pusher, Iiwa) and sc.push_cycle.period == 7.0 and sc.pusher.arm.retreat_time == 1.0
    assert sc.push_cycle.approach_time == arm_push_cycle().approach_time  # the arm's cycle, one field changed
    assert isinstance(sc.camera, RenderedCamera) and sc.camera.eye == [0.75, 0.1, 0.65] and sc.camera.fov_y == 0.8
    assert isinstance(sc.plant, MultibodyPile) and sc.plant.substeps == 2
    assert sc.planner == BeamSearch(horizon=3, beam=4) and sc.adaptation == RlsAdaptation(forgetting=0.95)
    defaults = load_scenario(data="pusher: {push_cycle: {period: 8.0}}\n")
    assert isinstance(defaults.pusher, ScriptedBar) and defaults.push_cycle.period == 8.0
    assert (defaults.camera, defaults.plant, defaults.planner, defaults.adaptation) == (
        RasterCamera(),
        PymunkPile(),
        Greedy(),
        NoAdaptation(),
    )
    assert load_scenario(data="pusher: !Iiwa {}\n").push_cycle == arm_push_cycle()


def test_a_built_scenario_refuses_assignment_at_any_depth():
    sc = ClosedLoopScenario()
    for owner, name, value in (
        (sc, "seed", 3),
        (sc.pile, "count", 5),
        (sc.push_cycle, "period", 8.0),
        (sc.planner, "horizon", 2),
    ):
        with pytest.raises(AttributeError, match="immutable once built: cannot set"):
            setattr(owner, name, value)
    loaded = load_scenario(data="seed: 2\npusher: !Iiwa {}\n")
    with pytest.raises(AttributeError, match="immutable"):
        loaded.pusher.arm.kp = 1.0
    pile = PileParams(count=20)  # a caller's configuration stays its own (and mutable)
    sc = ClosedLoopScenario(pile=pile)
    pile.count = 30
    assert sc.pile.count == 20


def test_replace_builds_a_new_validated_scenario():
    sc = ClosedLoopScenario()
    changed = dataclasses.replace(sc, seed=5)
    assert changed.seed == 5 and sc.seed == 0
    with pytest.raises(AttributeError):
        changed.seed = 6
    with pytest.raises(ValueError, match="the oracle plans one push ahead only"):
        dataclasses.replace(sc, model="oracle", planner=BeamSearch())
    with pytest.raises(ValueError, match="push period of at least"):
        sc.replace(pusher=Iiwa(push_cycle=PushCycle()))
    with pytest.raises(ValueError, match="only the switched-linear model adapts online"):
        sc.replace(model="identity", adaptation=RlsAdaptation())
    with pytest.raises(ValueError, match="scenario.plant must be one of"):
        sc.replace(plant="multibody")


@pytest.mark.parametrize(
    "flags, yaml",
    [
        ({"arm": True}, "pusher: !Iiwa {}\n"),
        ({"camera": "rendered"}, "camera: !RenderedCamera {}\n"),
        ({"plant": "multibody"}, "plant: !MultibodyPile {}\n"),
        ({"horizon": 2}, "planner: !BeamSearch {horizon: 2}\n"),
        ({"horizon": 3, "beam": 8}, "planner: !BeamSearch {horizon: 3, beam: 8}\n"),
        ({"beam": 8}, ""),  # a beam without a horizon plans greedily, as before
        ({"adapt": True}, "adaptation: !RlsAdaptation {}\n"),
        ({"carrots": 40, "seed": 3, "norm": "inf"}, "pile: {count: 40}\nseed: 3\nnorm: .inf\n"),
    ],
)
def test_a_flag_override_equals_the_yaml_field(flags, yaml):
    from pile_drake.cli.scenario_flags import scenario_with_flags

    assert scenario_with_flags(ClosedLoopScenario(), flags) == (
        load_scenario(data=yaml) if yaml else ClosedLoopScenario()
    )


def test_a_flag_keeps_what_the_yaml_set_for_its_variant():
    from pile_drake.cli.scenario_flags import scenario_with_flags

    sc = load_scenario(
        data="camera: !RenderedCamera {fov_y: 0.8}\nplant: !MultibodyPile {substeps: 2}\n"
        "pusher: !Iiwa {arm: {kp: 300.0}}\nplanner: !BeamSearch {beam: 7}\n"
    )
    again = scenario_with_flags(sc, {"camera": "rendered", "plant": "multibody", "arm": True, "horizon": 3})
    assert again.camera.fov_y == 0.8 and again.plant.substeps == 2 and again.pusher.arm.kp == 300.0
    assert again.planner == BeamSearch(horizon=3, beam=7)
    assert isinstance(scenario_with_flags(sc, {"horizon": 1}).planner, Greedy)


@pytest.mark.parametrize(
    "text, line",
    [
        ("arm: true\n", "'arm' is now 'pusher: !Iiwa {}'"),
        ("camera: rendered\n", "'camera: rendered' is now 'camera: !RenderedCamera {}'"),
        ("plant: multibody\n", "'plant: multibody' is now 'plant: !MultibodyPile {}'"),
        ("horizon: 2\n", "'horizon' is now 'planner: !BeamSearch {horizon: 2, beam: 4}'"),
        ("adapt: true\n", "'adapt' is now 'adaptation: !RlsAdaptation {}'"),
        ("rendered_camera: {fov_y: 0.8}\n", "'rendered_camera' is now 'camera: !RenderedCamera {...}'"),
        ("multibody: {substeps: 2}\n", "'multibody' is now 'plant: !MultibodyPile {...}'"),
        ("push_cycle: {period: 6.0}\n", "'push_cycle' is now 'pusher: {push_cycle: {...}}'"),
    ],
)
def test_an_old_flat_key_is_one_line_naming_the_new_form(tmp_path, text, line):
    path = tmp_path / "old.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: {line}") and "\n" not in str(err.value)


def old_form(**changes) -> dict:
    """Today's ClosedLoopScenario.to_dict() of the defaults, written out by hand (the shape
    of every kept run's scenario and run_key), with ``changes``."""
    flat = {
        "seed": 0,
        "model": "linear",
        "target": "square",
        "target_scale": 1.0,
        "target_fill": 0.0,
        "horizon": 1,
        "beam": 4,
        "adapt": False,
        "adapt_forgetting": 0.99,
        "adapt_prior": 0.1,
        "adapt_reference": "",
        "norm": 2.0,
        "resolution": 32,
        "pushes": 30,
        "oracle_max_simulated": 48,
        "oracle_proposal": "auto",
        "model_path": "",
        "pile": dataclasses.asdict(PileParams()),
        "push_cycle": dataclasses.asdict(PushCycle()),
        "action_grid": {"positions": 9, "extent": 0.24, "headings": 8, "lengths": [0.04, 0.08, 0.12, 0.16, 0.2]},
        "arm": False,
        "camera": "raster",
        "arm_cycle": dataclasses.asdict(ArmPushCycle()),
        "rendered_camera": {
            "eye": [0.0, 0.0, 1.0],
            "target": [0.0, 0.0, 0.0],
            "up": [0.0, 1.0, 0.0],
            "width": 480,
            "height": 480,
            "fov_y": 0.62,
            "light_intensity": 1.0,
            "light_color": [1.0, 1.0, 1.0],
        },
        "plant": "pymunk",
        "multibody": dataclasses.asdict(MultibodyPile()),
    }
    for key, value in changes.items():
        if isinstance(value, dict):
            flat[key] = {**flat[key], **value}
        else:
            flat[key] = value
    return flat


@pytest.mark.parametrize(
    "scenario, old",
    [
        (ClosedLoopScenario(), old_form()),
        (
            ClosedLoopScenario(seed=7, model="oracle", pushes=40, pile=PileParams(count=60)),
            old_form(seed=7, model="oracle", pushes=40, pile={"count": 60}),
        ),
        (
            ClosedLoopScenario(planner=BeamSearch(horizon=2, beam=3), target_fill=0.6, pile=PileParams(count=150)),
            old_form(horizon=2, beam=3, target_fill=0.6, pile={"count": 150}),
        ),
        (
            ClosedLoopScenario(adaptation=RlsAdaptation(forgetting=0.95), plant=MultibodyPile(substeps=2)),
            old_form(adapt=True, adapt_forgetting=0.95, plant="multibody", multibody={"substeps": 2}),
        ),
        (
            ClosedLoopScenario(pusher=Iiwa(), camera=RenderedCamera(fov_y=0.8)),
            old_form(
                arm=True,
                camera="rendered",
                push_cycle=dataclasses.asdict(arm_push_cycle()),
                rendered_camera={"fov_y": 0.8},
            ),
        ),
    ],
)
def test_the_flat_form_and_the_cache_key_are_todays(scenario, old):
    """The flat form (worker jobs, kept runs' scenario and run_key) is the dict the
    scenario had before it was typed, and it reads back to the same scenario."""
    from pile_drake.report.cached_runs import run_key

    assert flat_scenario_dict(scenario) == old and scenario.to_dict() == old
    assert list(flat_scenario_dict(scenario)) == list(old)
    assert run_key(scenario.to_dict()) == run_key(old)
    assert scenario_from_flat_dict(old) == scenario == ClosedLoopScenario.from_dict(old)


def test_the_flat_form_keeps_its_old_checks():
    with pytest.raises(ValueError, match="adapt_reference is scored beside an adapting model: set adapt too"):
        scenario_from_flat_dict({"adapt_reference": "model.npz"})
    with pytest.raises(ValueError, match="scenario.camera must be one of raster, rendered, got 'lidar'"):
        scenario_from_flat_dict({"camera": "lidar"})
    with pytest.raises(ValueError, match=r"beam must be in \[1, 1000\]"):
        scenario_from_flat_dict({"horizon": 2, "beam": 0})
    with pytest.raises(ValueError, match="ClosedLoopScenario has no field 'pusher'"):
        scenario_from_flat_dict({"pusher": {}})


def test_the_plant_is_chosen_by_its_variant_and_validated(tmp_path):
    from pile_drake.multibody.physics import MultibodyPilePhysics

    path = tmp_path / "mb.yaml"
    path.write_text("plant: !MultibodyPile {substeps: 2}\npile: {count: 10}\n")
    sc = load_scenario(path)
    physics, state = parts.make_pile(sc)
    assert isinstance(physics, MultibodyPilePhysics) and physics.config.substeps == 2
    assert state.shape == (physics.layout.size,)
    with pytest.raises(ValueError, match="scenario.plant must be one of PymunkPile, MultibodyPile"):
        ClosedLoopScenario(plant="bullet")
    path.write_text("plant: !MultibodyPile {substeps: 0}\n")
    with pytest.raises(ValueError, match="'plant.substeps' must be in"):
        load_scenario(path)


def test_a_target_fill_sizes_the_target_to_this_seeds_pile():
    from pile_drake.pile.pymunk_engine import PilePhysics

    sc = ClosedLoopScenario(seed=3, target_fill=0.6, pile=PileParams(count=200))
    carrot_area = PilePhysics.random(sc.pile, 3)[0].shapes.areas.sum()
    target = parts.make_target(sc)
    assert target.fine_mask.mean() * sc.pile.board.side**2 == pytest.approx(carrot_area / 0.6, rel=0.01)
    assert parts.fitting_scale(sc) > 1.3  # 200 pieces need a bigger square than the default
    with pytest.raises(ValueError, match="leave target_scale at 1"):
        sc.replace(target_scale=1.2)


def test_planning_fields_are_validated():
    with pytest.raises(ValueError, match="horizon must be in"):
        BeamSearch(horizon=0)
    with pytest.raises(ValueError, match="the oracle plans one push ahead only"):
        ClosedLoopScenario(model="oracle", planner=BeamSearch(horizon=2))
    assert ClosedLoopScenario(planner=BeamSearch(horizon=3, beam=2)).planner.horizon == 3


def test_the_slippery_example_loads_outside_the_training_range():
    from pathlib import Path

    sc = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "slippery.yaml")
    assert sc.pile.friction == 0.2 and sc.model == "linear" and not sc.adapts


def test_an_adaptation_reference_is_loaded_beside_the_adapting_model():
    from pile_drake.foresight.registry import shipped_model_path

    path = str(shipped_model_path("linear"))
    sc = ClosedLoopScenario(adaptation=RlsAdaptation(reference=path))
    physics, _ = parts.make_pile(sc)
    model, adaptation = parts.make_adaptation(sc, parts.make_model(sc, physics))
    assert adaptation.reference is not None and adaptation.reference is not adaptation.fixed
    assert model is adaptation.model
    with pytest.raises(ValueError, match="no model file at /no/such/model.npz"):
        RlsAdaptation(reference="/no/such/model.npz")
