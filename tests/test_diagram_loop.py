import json

import numpy as np
import pytest

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.loops.results import summary_line
from pile_drake.diagrams import build_closed_loop
from pile_drake.scenario import ClosedLoopScenario, dump_scenario, load_scenario


def small(**kw):
    sc = ClosedLoopScenario(pushes=3, oracle_max_simulated=10, **kw)
    sc.pile.count = 30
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
        assert set(step) == {"k", "action", "V", "V_true", "coverage", "predicted_V", "control_seconds"}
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
    strip = lambda r: [{k: v for k, v in s.items() if k != "control_seconds"} for s in r["steps"]]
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
