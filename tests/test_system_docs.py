"""Every LeafSystem documents its ports in a ``.. pydrake_system::`` block, and the block
matches the ports a real instance declares."""

import importlib
import inspect
import pkgutil
import textwrap

import pytest
import yaml
from drake import lcmt_iiwa_command
from pydrake.geometry import Meshcat
from pydrake.systems.framework import LeafSystem

import pile_drake
from pile_drake.diagrams import build_closed_loop
from pile_drake.foresight import IdentityModel
from pile_drake.hardware.message_decoding import decode_command
from pile_drake.hardware.message_gate import LcmMessageGate
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.scenario import ClosedLoopScenario, MultibodyPile, arm_scenario
from pile_drake.systems import ForesightPredictor, LyapunovGreedyController, PilePlant, ScriptedPusher

DIRECTIVE = ".. pydrake_system::"

# Subsystems of the arm closed loop below, by name. With the oracle (needs the pile
# state), the arm (the controller gets ``allowed_actions``), a SceneGraph (the plant's
# ``geometry_pose``), Meshcat (predictor, inspector, camera panel) and recording (the
# recorder), every conditional port exists, so these are compared exactly.
ARM_LOOP_SYSTEMS = (
    "pile_plant",
    "raster_camera",
    "controller",
    "foresight_predictor",
    "pile_inspector",
    "pile_recorder",
    "arm_push_executor",
    "pusher_pose_from_arm",
    "arm_tracking_monitor",
    "rgb_to_pile_image",
    "camera_panel",
)


# Ports of another mode of the same class, which the arm loop's instance cannot have: the
# controller decides on request only with period=None (tested below).
OTHER_MODE = {"LyapunovGreedyController": ("decision_request",)}


@pytest.fixture(scope="module")
def arm_loop():
    sc = ClosedLoopScenario(model="oracle", pushes=1, pile=PileParams(count=20))
    return build_closed_loop(arm_scenario(sc, camera="rendered"), meshcat=Meshcat(), recording=True)


# The multibody pile in the arm's plant is read off it, not simulated by a PilePlant.
MULTIBODY_ARM_SYSTEMS = ("pile_reader",)


@pytest.fixture(scope="module")
def multibody_arm_loop():
    sc = ClosedLoopScenario(pushes=1, plant=MultibodyPile(), pile=PileParams(count=5))
    return build_closed_loop(arm_scenario(sc, camera="raster"))


@pytest.fixture(scope="module")
def full_systems(arm_loop, multibody_arm_loop):
    """One instance of every LeafSystem class, each with all of its ports."""
    systems = {name: arm_loop.diagram.GetSubsystemByName(name) for name in ARM_LOOP_SYSTEMS}
    # The message gate, as the simulated robot puts it before Drake's command receiver.
    systems["command_gate"] = LcmMessageGate("IIWA_COMMAND", lcmt_iiwa_command, lambda data: decode_command(data, 7))
    systems.update({name: multibody_arm_loop.diagram.GetSubsystemByName(name) for name in MULTIBODY_ARM_SYSTEMS})
    # The arm loop has no scripted bar; it is cheap to build on its own.
    systems["scripted_pusher"] = ScriptedPusher(PushCycle(), arm_loop.physics.params, arm_loop.physics.home_pusher())
    return systems


def doc_block(cls) -> dict:
    """The YAML of the class docstring's single ``.. pydrake_system::`` block."""
    assert cls.__doc__, f"{cls.__name__} has no docstring"
    lines = inspect.cleandoc(cls.__doc__).splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == DIRECTIVE]
    assert len(starts) == 1, f"{cls.__name__}: expected one {DIRECTIVE!r} block, found {len(starts)}"
    start = starts[0]
    indent = len(lines[start]) - len(lines[start].lstrip())
    body = []
    for line in lines[start + 1 :]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent:
            break
        body.append(line)
    assert len(lines) == start + 1 + len(body), f"{cls.__name__}: the {DIRECTIVE} block must end the docstring"
    data = yaml.safe_load(textwrap.dedent("\n".join(body)))
    assert isinstance(data, dict), f"{cls.__name__}: the {DIRECTIVE} block is not a YAML mapping"
    assert set(data) <= {"name", "input_ports", "output_ports"}, f"{cls.__name__}: unexpected keys {sorted(data)}"
    for key in ("input_ports", "output_ports"):
        if key in data:  # a system without such ports omits the key
            ports = data[key]
            assert isinstance(ports, list) and ports and all(isinstance(p, str) for p in ports), (
                f"{cls.__name__}: {key} must be a non-empty list of port names (omit it when there are none)"
            )
    return data


def input_names(system) -> list[str]:
    return [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]


def output_names(system) -> list[str]:
    return [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]


def is_subsequence(actual, documented) -> bool:
    it = iter(documented)
    return all(name in it for name in actual)


@pytest.mark.parametrize("name", ARM_LOOP_SYSTEMS + MULTIBODY_ARM_SYSTEMS + ("scripted_pusher", "command_gate"))
def test_documented_ports_are_the_declared_ports(full_systems, name):
    system = full_systems[name]
    cls = type(system)
    block = doc_block(cls)
    assert block.get("name") == cls.__name__, f"{cls.__name__}: the block names {block.get('name')!r}"
    # In declaration order: the order of get_input_port(i) / get_output_port(i).
    documented = [p for p in block.get("input_ports", []) if p not in OTHER_MODE.get(cls.__name__, ())]
    assert documented == input_names(system), f"{cls.__name__} input ports"
    assert block.get("output_ports", []) == output_names(system), f"{cls.__name__} output ports"


def test_systems_without_optional_ports_declare_only_documented_ones(arm_loop):
    """The configurations where the conditional ports are absent: what exists is then a
    subset (in order) of the documentation, since the block lists the optional ports too."""
    n = arm_loop.lyapunov.resolution
    model = IdentityModel(n)
    assert not model.requires_pile_state
    minimal = [
        PilePlant(arm_loop.physics, arm_loop.initial_state),  # no SceneGraph: no geometry_pose
        LyapunovGreedyController(model, arm_loop.lyapunov, arm_loop.actions, period=1.0),  # no pile_state, no mask
        ForesightPredictor(model),  # no pile_state
    ]
    for system in minimal:
        block = doc_block(type(system))
        assert is_subsequence(input_names(system), block.get("input_ports", [])), type(system).__name__
        assert is_subsequence(output_names(system), block.get("output_ports", [])), type(system).__name__
        # the minimal build really lacks something, or this check would repeat the one above
        assert len(input_names(system)) + len(output_names(system)) < len(block.get("input_ports", [])) + len(
            block.get("output_ports", [])
        ), type(system).__name__


def package_leaf_systems() -> set[type]:
    found = set()
    for info in pkgutil.walk_packages(pile_drake.__path__, pile_drake.__name__ + "."):
        if info.name == "pile_drake.cli.__main__":
            continue
        module = importlib.import_module(info.name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, LeafSystem) and obj.__module__.split(".")[0] == "pile_drake":
                found.add(obj)
    return found


def test_every_package_leaf_system_has_a_port_block_and_a_port_check(full_systems):
    found = package_leaf_systems()
    assert len(found) >= len(full_systems)  # the walk did reach the systems
    missing = sorted(f"{c.__module__}.{c.__qualname__}" for c in found if DIRECTIVE not in (c.__doc__ or ""))
    assert not missing, f"LeafSystems without a {DIRECTIVE} block in their docstring: {missing}"
    # A new system also needs an instance in full_systems, so its block is checked against its ports.
    unchecked = sorted(f"{c.__module__}.{c.__qualname__}" for c in found - {type(s) for s in full_systems.values()})
    assert not unchecked, f"LeafSystems not covered by test_documented_ports_are_the_declared_ports: {unchecked}"


def test_the_controller_on_request_declares_its_documented_ports():
    from pile_drake import scenario_parts as parts

    sc = ClosedLoopScenario(pushes=1)
    controller = LyapunovGreedyController(
        IdentityModel(sc.resolution), parts.make_lyapunov(sc), parts.make_actions(sc), None, action_mask=True
    )
    block = doc_block(LyapunovGreedyController)
    # everything but the oracle's pile_state, which an image model does not read
    assert [p for p in block["input_ports"] if p != "pile_state"] == input_names(controller)
    assert block["output_ports"] == output_names(controller)
