import numpy as np
import pytest
from pydrake.geometry import Role, SceneGraph
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.systems import PilePlant, ScriptedPusher

ACTION = [-0.2, 0.0, 0.0, 0.2]


def build(physics, state, action=ACTION, scene_graph=True):
    builder = DiagramBuilder()
    sg = builder.AddSystem(SceneGraph()) if scene_graph else None
    plant = builder.AddSystem(PilePlant(physics, state, sg))
    pusher = builder.AddSystem(ScriptedPusher(PushCycle(), physics.params, physics.home_pusher()))
    src = builder.AddSystem(ConstantVectorSource(np.asarray(action, dtype=float)))
    builder.Connect(src.get_output_port(), pusher.GetInputPort("action"))
    builder.Connect(pusher.GetOutputPort("pusher_pose"), plant.GetInputPort("pusher_pose"))
    if sg is not None:
        builder.Connect(plant.GetOutputPort("geometry_pose"), sg.get_source_pose_port(plant.source_id))
    return builder.Build(), plant, sg


def pile_of(plant, diagram_context):
    return plant.get_pile_state(plant.GetMyContextFromRoot(diagram_context))


def test_ports_follow_the_design(small_pile):
    physics, state = small_pile
    diagram, plant, _ = build(physics, state)
    assert plant.GetInputPort("pusher_pose")
    n = physics.params.count
    assert plant.GetOutputPort("carrot_poses").size() == 3 * n
    assert plant.GetOutputPort("pile_state").size() == physics.layout.size
    assert plant.GetOutputPort("geometry_pose")
    ctx = diagram.CreateDefaultContext()
    poses = plant.GetOutputPort("carrot_poses").Eval(plant.GetMyContextFromRoot(ctx))
    assert np.array_equal(poses.reshape(-1, 3), physics.carrot_poses(state))


def test_one_push_in_drake_equals_the_core_simulation(small_pile):
    physics, state = small_pile
    diagram, plant, _ = build(physics, state)
    sim = Simulator(diagram)
    sim.AdvanceTo(PushCycle().period)
    drake_state = pile_of(plant, sim.get_context())
    core_state = simulate_cycle(physics, state, ACTION, PushCycle())
    assert not np.array_equal(drake_state, state)
    np.testing.assert_allclose(drake_state, core_state, atol=1e-9)


def test_cloning_a_context_clones_the_pile(small_pile):
    physics, state = small_pile
    diagram, plant, _ = build(physics, state)
    sim = Simulator(diagram)
    sim.AdvanceTo(1.5)
    clone = sim.get_context().Clone()
    assert np.array_equal(pile_of(plant, clone), pile_of(plant, sim.get_context()))
    sim.AdvanceTo(2.5)  # the original moves on; the clone does not
    assert np.array_equal(pile_of(plant, clone), pile_of(plant, clone.Clone()))
    assert not np.array_equal(pile_of(plant, clone), pile_of(plant, sim.get_context()))


def test_interleaved_clones_match_stepping_alone(small_pile):
    physics, state = small_pile
    diagram, plant, _ = build(physics, state)
    start = diagram.CreateDefaultContext()
    a = Simulator(diagram, start.Clone())
    b = Simulator(diagram, start.Clone())
    alone = Simulator(diagram, start.Clone())
    times = np.arange(0.3, 3.6, 0.3)
    for t in times:
        a.AdvanceTo(t)
        b.AdvanceTo(t)
    alone.AdvanceTo(times[-1])
    sa, sb, s1 = (pile_of(plant, s.get_context()) for s in (a, b, alone))
    assert not np.array_equal(s1, state)
    assert np.array_equal(sa, s1) and np.array_equal(sb, s1)


def test_geometry_is_registered_for_illustration_and_perception(small_pile):
    physics, state = small_pile
    diagram, plant, sg = build(physics, state)
    inspector = sg.model_inspector()
    n = physics.params.count
    for role in (Role.kIllustration, Role.kPerception):
        # board + 4 rim walls + pieces + bar
        assert inspector.NumGeometriesWithRole(role) == 1 + 4 + n + 1
    names = {inspector.GetName(g) for g in inspector.GetAllGeometryIds()}
    assert {"carrot_0", f"carrot_{n - 1}", "pusher_bar", "board"} <= names
    gid = next(g for g in inspector.GetAllGeometryIds() if inspector.GetName(g) == "carrot_0")
    assert type(inspector.GetShape(gid)).__name__ == "Convex"


def test_carrot_frames_follow_the_pile(small_pile):
    physics, state = small_pile
    X_WB = RigidTransform([0.6, 0.0, 0.1])
    builder = DiagramBuilder()
    sg = builder.AddSystem(SceneGraph())
    plant = builder.AddSystem(PilePlant(physics, state, sg, X_WB=X_WB))
    builder.Build()
    ctx = plant.CreateDefaultContext()
    poses = plant.GetOutputPort("geometry_pose").Eval(ctx)
    x, y, _ = physics.carrot_poses(state)[0]
    frame = plant._carrot_frames[0]
    assert np.allclose(poses.value(frame).translation(), [0.6 + x, y, 0.1])


def test_unconnected_pusher_leaves_a_resting_pile_alone(small_pile):
    physics, state = small_pile
    builder = DiagramBuilder()
    plant = builder.AddSystem(PilePlant(physics, state))
    sim = Simulator(builder.Build())
    sim.AdvanceTo(1.0)
    assert np.array_equal(pile_of(plant, sim.get_context()), state)
    with pytest.raises(ValueError, match="entries for 40 carrots"):
        plant.set_pile_state(plant.GetMyContextFromRoot(sim.get_mutable_context()), state[:10])


def test_a_multibody_pile_clones_with_its_context_and_draws_its_tilt():
    from pile_drake.multibody.physics import MultibodyPilePhysics
    from pile_drake.pile.params import PileParams

    physics, state = MultibodyPilePhysics.random(PileParams(count=20), 2)
    poses = physics.carrot_poses(state)
    diagram, plant, sg = build(physics, state, action=[poses[0, 0] - 0.06, poses[0, 1], 0.0, 0.12])
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.5)  # mid-push
    clone = simulator.get_context().Clone()
    simulator.AdvanceTo(4.0)
    other = Simulator(diagram, clone)
    other.AdvanceTo(4.0)
    a, b = pile_of(plant, simulator.get_context()), pile_of(plant, other.get_context())
    assert np.array_equal(a, b) and not np.array_equal(a, state)
    # the drawn prisms hang from each piece's bottom face, as the physics has it
    tilted = a.copy()
    piece = physics.layout.pieces(tilted)[0]
    piece[:4] = [np.cos(0.2), np.sin(0.2), 0.0, 0.0]  # tipped 0.4 rad about x
    ctx = simulator.get_mutable_context()
    plant.set_pile_state(plant.GetMyMutableContextFromRoot(ctx), tilted)
    X = plant.GetOutputPort("geometry_pose").Eval(plant.GetMyContextFromRoot(ctx)).value(plant._carrot_frames[0])
    assert np.allclose(X.rotation().matrix(), physics.carrot_transforms(tilted)[0].rotation().matrix())
    assert plant.carrot_height == physics.config.height
