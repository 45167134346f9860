"""The scenario: YAML files that are wrong in any way stop with one line naming the file
and the key; what a scenario builds."""

import numpy as np
import pytest

from pile_drake.scenario import ClosedLoopScenario, load_scenario


@pytest.mark.parametrize("text, message", [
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
    ("push_cycle: {period: 1.0}\n", "push period of at least"),
])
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
    sc = ClosedLoopScenario(seed=3, target="ring", pushes=1)
    sc.pile.count = 20
    physics, state = sc.make_pile()
    again = sc.make_pile()[1]
    assert np.array_equal(state, again) and physics.params.count == 20
    assert sc.make_lyapunov().target.name == "ring" and sc.make_actions().shape == (3240, 4)
    assert sc.make_model(physics).name == "linear"
    assert sc.replace(model="oracle").make_model(physics).physics is physics


def test_the_plant_is_chosen_by_name_and_validated(tmp_path):
    from pile_drake.multibody.physics import MultibodyPilePhysics

    path = tmp_path / "mb.yaml"
    path.write_text("plant: multibody\npile: {count: 10}\nmultibody: {substeps: 2}\n")
    sc = load_scenario(path)
    physics, state = sc.make_pile()
    assert isinstance(physics, MultibodyPilePhysics) and physics.config.substeps == 2
    assert state.shape == (physics.layout.size,)
    with pytest.raises(ValueError, match="scenario.plant must be one of pymunk, multibody"):
        ClosedLoopScenario(plant="bullet")
    path.write_text("plant: multibody\nmultibody: {substeps: 0}\n")
    with pytest.raises(ValueError, match="substeps"):
        load_scenario(path)


def test_a_target_fill_sizes_the_target_to_this_seeds_pile():
    from pile_drake.pile.pymunk_engine import PilePhysics

    sc = ClosedLoopScenario(seed=3, target_fill=0.6)
    sc.pile.count = 200
    sc.validate()
    carrot_area = PilePhysics.random(sc.pile, 3)[0].shapes.areas.sum()
    target = sc.make_target()
    assert target.fine_mask.mean() * sc.pile.board.side ** 2 == pytest.approx(carrot_area / 0.6, rel=0.01)
    assert sc.fitting_scale() > 1.3  # 200 pieces need a bigger square than the default
    with pytest.raises(ValueError, match="leave target_scale at 1"):
        sc.replace(target_scale=1.2).validate()


def test_planning_fields_are_validated():
    with pytest.raises(ValueError, match="horizon must be in"):
        ClosedLoopScenario(horizon=0).validate()
    with pytest.raises(ValueError, match="the oracle plans one push ahead only"):
        ClosedLoopScenario(model="oracle", horizon=2).validate()
    ClosedLoopScenario(horizon=3, beam=2).validate()


def test_the_slippery_example_loads_outside_the_training_range():
    from pathlib import Path

    sc = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "slippery.yaml")
    assert sc.pile.friction == 0.2 and sc.model == "linear" and not sc.adapt


def test_an_adaptation_reference_is_loaded_beside_the_adapting_model():
    from pile_drake.foresight.registry import shipped_model_path

    with pytest.raises(ValueError, match="adapt_reference is scored beside an adapting model"):
        ClosedLoopScenario(adapt_reference="model.npz").validate()
    path = str(shipped_model_path("linear"))
    sc = ClosedLoopScenario(adapt=True, adapt_reference=path)
    sc.validate()
    physics, _ = sc.make_pile()
    model, adaptation = sc.make_adaptation(sc.make_model(physics))
    assert adaptation.reference is not None and adaptation.reference is not adaptation.fixed
    assert model is adaptation.model
    with pytest.raises(ValueError, match="no model file at /no/such/model.npz"):
        ClosedLoopScenario(adapt=True, adapt_reference="/no/such/model.npz").validate()
