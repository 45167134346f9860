import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from pile_drake.diagrams import build_closed_loop
from pile_drake.loops.diagram_loop import make_explorer
from pile_drake.pile.params import PileParams
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.visualization.explorer import RUN, SLIDERS, STEP, STOP


def click(meshcat, name):
    """Inject a browser button click (the msgpack message Meshcat's page sends)."""

    def s(text):
        b = text.encode()
        return bytes([0xA0 | len(b)]) + b

    meshcat._InjectWebsocketMessage(bytes([0x82]) + s("type") + s("button") + s("name") + s(name))


def setup():
    sc = ClosedLoopScenario(model="linear", pushes=2, pile=PileParams(count=40))
    meshcat = Meshcat()
    loop = build_closed_loop(sc, meshcat=meshcat)
    sim = Simulator(loop.diagram)
    sim.AdvanceTo(0.03)
    return meshcat, loop, sim, make_explorer(meshcat, loop)


def test_sliders_preview_the_chosen_model():
    meshcat, loop, sim, explorer = setup()
    assert set(explorer.names) >= {"linear", "identity", "oracle"}
    for name, value in zip(SLIDERS, (-0.1, 0.05, 0.3, 0.12)):
        meshcat.SetSliderValue(name, value)
    meshcat.SetSliderValue(explorer.model_slider, explorer.names.index("linear"))
    shown = explorer.preview(sim.get_context())
    assert np.allclose(shown["action"], [-0.1, 0.05, 0.3, 0.12])
    image = loop.diagram.GetOutputPort("image").Eval(sim.get_context())
    expected = loop.model.predict(image, shown["action"][None])[0]
    assert np.allclose(shown["predicted_image"], expected)
    assert shown["predicted_V"] == loop.lyapunov.value(expected)
    assert meshcat.HasPath("/pile_inspector/explore/image") and meshcat.HasPath(
        "/pile_inspector/explore/push_rectangle"
    )
    meshcat.SetSliderValue(explorer.model_slider, explorer.names.index("oracle"))
    assert explorer.preview(sim.get_context())["model"] == "oracle"


def test_buttons_step_run_and_stop():
    meshcat, loop, sim, explorer = setup()
    assert explorer.wait(sim.get_context(), timeout=0.2) == "timeout"
    click(meshcat, STEP)
    assert explorer.wait(sim.get_context(), timeout=2.0) == "step"
    click(meshcat, STOP)
    assert explorer.wait(sim.get_context(), timeout=2.0) == "stop"
    click(meshcat, RUN)
    assert explorer.wait(sim.get_context(), timeout=2.0) == "run"
    assert explorer.wait(sim.get_context(), timeout=0.1) == "run"  # runs on without waiting
