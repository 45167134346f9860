import json

import numpy as np
import pytest

from pile_drake.diagrams import build_closed_loop
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.loops.results import summary_line
from pile_drake.pile.params import PileParams
from pile_drake.scenario import ClosedLoopScenario, MultibodyPile, RenderedCamera, dump_scenario, load_scenario


def small(**kw):
    sc = ClosedLoopScenario(pushes=3, oracle_max_simulated=10, **kw, pile=PileParams(count=30))
    return sc


@pytest.fixture(scope="module")
def oracle_run():
    return run_closed_loop(small(seed=2, model="oracle"), progress=False, record_images=True)


def test_result_has_the_documented_fields(oracle_run):
    r = oracle_run.result
    for key in ("model", "target", "seed", "carrots", "resolution", "initial", "final", "steps"):
        assert key in r
    assert (r["model"], r["target"], r["seed"], r["carrots"], r["resolution"]) == ("oracle", "square", 2, 30, 32)
    assert set(r["initial"]) == {"V", "V_true", "coverage"}
    assert set(r["final"]) == {"V", "V_true", "coverage", "carrots_off_board"}
    assert len(r["steps"]) == 3
    for k, step in enumerate(r["steps"]):
        assert step["k"] == k and len(step["action"]) == 4
        assert set(step) == {
            "k",
            "action",
            "V",
            "V_true",
            "coverage",
            "predicted_V",
            "control_seconds",
            "max_piece_displacement",
        }
        assert step["max_piece_displacement"] >= 0.0
    json.dumps(r, allow_nan=False)
    assert "oracle seed 2" in summary_line(r)


def test_oracle_loop_descends(oracle_run):
    r = oracle_run.result
    assert r["final"]["V_true"] < r["initial"]["V_true"]
    assert r["final"]["carrots_off_board"] == 0
    # the oracle's prediction is the simulation the plant then runs
    for step in r["steps"]:
        assert step["predicted_V"] == pytest.approx(step["V"], abs=1e-6)
    assert len(oracle_run.images) == 4


def test_same_seed_same_run(oracle_run):
    again = run_closed_loop(small(seed=2, model="oracle"), progress=False, record_images=True)

    def strip(r):
        return [{k: v for k, v in s.items() if k != "control_seconds"} for s in r["steps"]]

    assert strip(again.result) == strip(oracle_run.result)
    assert all(np.array_equal(a, b) for a, b in zip(again.images, oracle_run.images))


def test_identity_model_runs_on_any_target():
    r = run_closed_loop(small(model="identity", target="ring"), progress=False).result
    assert r["model"] == "identity" and r["target"] == "ring"
    # identity predicts no change anywhere: it picks the first grid action every time
    assert all(s["action"] == r["steps"][0]["action"] for s in r["steps"])


def test_scenario_yaml_round_trip(tmp_path):
    sc = small(seed=5, target="L")
    path = tmp_path / "scenario.yaml"
    path.write_text(dump_scenario(sc))
    loaded = load_scenario(path)
    assert loaded == sc
    partial = load_scenario(data="seed: 9\npile: {count: 25}\naction_grid: {headings: 4}\n")
    assert partial.seed == 9 and partial.pile.count == 25 and partial.action_grid.headings == 4
    assert partial.pile.carrot_radius == ClosedLoopScenario().pile.carrot_radius
    with pytest.raises(ValueError, match="pushes"):
        load_scenario(data="pushes: -1\n")
    with pytest.raises(ValueError, match="push period of at least"):
        load_scenario(data="action_grid: {lengths: [0.5]}\n")


def test_builder_exports_ports():
    loop = build_closed_loop(small())
    for port in ("image", "carrot_poses", "action", "lyapunov_value", "predicted_lyapunov_value"):
        assert loop.diagram.GetOutputPort(port)
    assert loop.actions.shape == (3240, 4)


def test_the_multibody_pile_runs_in_the_loop_seen_by_the_rendered_camera():
    sc = small(seed=1, model="linear", plant=MultibodyPile(), camera=RenderedCamera()).replace(pushes=2)
    loop = build_closed_loop(sc)
    from pydrake.systems.analysis import Simulator

    from pile_drake.pile.state import PusherPose

    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    start = loop.physics.carrot_poses(loop.initial_state)
    for k in range(sc.pushes):
        simulator.AdvanceTo((k + 1) * sc.push_cycle.period)
        # at image time the bar is parked beyond the near rim: no pixel of the camera sees it
        sensor = loop.rendered_camera.sensor
        labels = sensor.label_image_output_port().Eval(sensor.GetMyContextFromRoot(context)).data
        assert not np.any(labels == 3)  # the bar's render label
        state = loop.plant.get_pile_state(loop.plant.GetMyContextFromRoot(context))
        assert loop.physics.layout.pusher(state).y < -sc.pile.board.half
        assert loop.physics.at_rest(state)
    poses = loop.diagram.GetOutputPort("carrot_poses").Eval(context).reshape(-1, 3)
    assert np.array_equal(poses, loop.physics.carrot_poses(state))
    assert np.linalg.norm(poses[:, :2] - start[:, :2], axis=1).max() > 5e-3  # the pushes moved pieces
    bar = PusherPose(*loop.physics.layout.bar(state)[:4])
    assert abs(bar.y - loop.physics.layout.pusher(state).y) < 0.01  # the PD bar followed its command


def test_multibody_run_reports_its_pile_at_image_time():
    run = run_closed_loop(small(seed=1, model="identity", plant=MultibodyPile()), progress=False)
    for step in run.result["steps"]:
        assert step["max_piece_speed"] < 1e-3 and 1 <= step["layers"] <= 2
    assert "fault" not in run.result


def test_a_pile_fault_stops_the_run_with_the_push_and_keeps_the_pushes_before(monkeypatch):
    from pile_drake.loops.core_loop import run_core_loop
    from pile_drake.multibody.physics import MultibodyPilePhysics
    from pile_drake.util.faults import PileFault

    calls = {"n": 0}
    real = MultibodyPilePhysics.check

    def failing(self, state):
        calls["n"] += 1
        if calls["n"] == 30:  # during the second push
            raise PileFault("carrot 5 is more than 10 mm under the board")
        return real(self, state)

    sc = small(seed=1, model="identity", plant=MultibodyPile())
    for run in (lambda: run_closed_loop(sc, progress=False).result, lambda: run_core_loop(sc)):
        calls["n"] = 0
        monkeypatch.setattr(MultibodyPilePhysics, "check", failing)
        result = run()
        monkeypatch.setattr(MultibodyPilePhysics, "check", real)
        assert result["partial"] and result["fault"]["message"].startswith("carrot 5")
        assert result["fault"]["push"] == len(result["steps"]) >= 1
        assert len(result["fault"]["action"]) == 4
