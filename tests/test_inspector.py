import numpy as np
import pytest
from pydrake.geometry import Meshcat

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.pile.params import PileParams
from pile_drake.scenario import ClosedLoopScenario


def small(model="linear", pushes=2):
    sc = ClosedLoopScenario(model=model, pushes=pushes, oracle_max_simulated=6, pile=PileParams(count=30))
    return sc


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_inspector_draws_panels_curve_and_rectangle(meshcat):
    run = run_closed_loop(small(), progress=False, meshcat=meshcat)
    root = "/pile_inspector"
    for path in (
        "labels/current",
        "labels/predicted",
        "labels/difference",
        "labels/distance",
        "static/distance",
        "target/0",
        "dynamic/current/current",
        "dynamic/current/predicted",
        "dynamic/current/previous_prediction",
        "dynamic/current/difference",
        "dynamic/current/push_rectangle",
        "dynamic/current/curve/V",
        "dynamic/current/status",
    ):
        assert meshcat.HasPath(f"{root}/{path}"), path
    assert meshcat.HasPath("/drake/visualizer/carrot_0") and meshcat.HasPath("/drake/visualizer/pusher")
    assert run.result["steps"][0]["V"] > 0


def test_inspector_history_is_context_state(meshcat):
    from pydrake.systems.analysis import Simulator

    from pile_drake.diagrams import build_closed_loop

    loop = build_closed_loop(small(), meshcat=meshcat)
    sim = Simulator(loop.diagram)
    period = loop.scenario.push_cycle.period
    sim.AdvanceTo(period + 0.05)
    ctx = loop.inspector.GetMyContextFromRoot(sim.get_context())
    hist = loop.inspector.history(ctx)
    assert len(hist["V"]) == 2 and np.all(np.isfinite(hist["V"])) and np.all(hist["V_true"] > 0)
    clone = sim.get_context().Clone()
    sim.AdvanceTo(2 * period + 0.05)
    assert len(loop.inspector.history(loop.inspector.GetMyContextFromRoot(clone))["V"]) == 2
    assert len(loop.inspector.history(ctx)["V"]) == 3


def test_oracle_predictions_are_drawn_too(meshcat):
    run_closed_loop(small(model="oracle", pushes=1), progress=False, meshcat=meshcat)
    assert meshcat.HasPath("/pile_inspector/dynamic/current/predicted")


def test_recording_writes_a_replay_with_sparse_keyframes(tmp_path, meshcat):

    html = tmp_path / "replay.html"
    run_closed_loop(small(pushes=2), progress=False, meshcat=meshcat, record_html=html)
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "set_animation" in text
    assert 1e5 < len(text) < 1.5e7
    # per-push panels are separate objects in a recording
    assert meshcat.HasPath("/pile_inspector/dynamic/0/current") and meshcat.HasPath("/pile_inspector/dynamic/1/current")


def test_recorder_keyframes_only_what_moves(meshcat):
    from pydrake.systems.analysis import Simulator

    from pile_drake.diagrams import build_closed_loop

    loop = build_closed_loop(small(pushes=1), meshcat=meshcat, recording=True, publish_period=0.1)
    recorder = next(s for s in loop.diagram.GetSystems() if s.get_name() == "pile_recorder")
    meshcat.StartRecording(10.0, True)
    Simulator(loop.diagram).AdvanceTo(loop.scenario.push_cycle.period)
    meshcat.StopRecording()
    frames = int(loop.scenario.push_cycle.period / 0.1)
    n = loop.scenario.pile.count + 1
    assert n <= recorder.keyframes < 0.5 * n * frames  # everything once, then only movers


def test_recording_needs_meshcat():
    with pytest.raises(ValueError, match="need a Meshcat"):
        run_closed_loop(small(), progress=False, record_html="x.html")
