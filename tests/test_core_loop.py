import sys

import pytest

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.loops.core_loop import run_core_loop
from pile_drake.scenario import ClosedLoopScenario


def without_timings(result: dict) -> dict:
    result = dict(result, steps=[{k: v for k, v in s.items() if k != "control_seconds"} for s in result["steps"]])
    result.pop("wall_seconds")
    return result


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_sweep_reproduces_the_drake_diagram_bit_for_bit(seed):
    """30 pushes: every action, V, V_true and coverage equal to the last bit (the core loop
    updates the pile with the poses as the plant receives them, at the same cycle times)."""
    sc = ClosedLoopScenario(model="linear", seed=seed, pushes=30)
    sc.pile.count = 60
    core = run_core_loop(sc)
    drake = run_closed_loop(sc, progress=False).result
    assert without_timings(core) == without_timings(drake)


def test_on_the_multibody_pile_too():
    """Its step is a pure function of the state, so the two loops agree on it as well (the
    diagram loop adds the pile's rest and layer figures)."""
    sc = ClosedLoopScenario(model="linear", seed=5, pushes=3, plant="multibody")
    sc.pile.count = 30
    core = without_timings(run_core_loop(sc))
    drake = without_timings(run_closed_loop(sc, progress=False).result)
    drake["steps"] = [{k: v for k, v in s.items() if k not in ("max_piece_speed", "layers")} for s in drake["steps"]]
    assert core == drake and core["plant"] == "multibody"


def test_the_oracle_too_with_its_state_seeded_random_subset():
    # The random subset is seeded by the pile state's bytes: equal only if the states are.
    sc = ClosedLoopScenario(model="oracle", pushes=4, oracle_max_simulated=6, oracle_proposal="random")
    sc.pile.count = 30
    assert without_timings(run_core_loop(sc)) == without_timings(run_closed_loop(sc, progress=False).result)


def test_sweep_workers_do_not_import_drake():
    code = ("import sys; from pile_drake.loops.core_loop import run_scenario_job; "
            "from pile_drake.scenario import ClosedLoopScenario; import dataclasses; "
            "sc = ClosedLoopScenario(model='identity', pushes=1); sc.pile.count = 20; "
            "run_scenario_job(dataclasses.asdict(sc)); print('pydrake' in sys.modules)")
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_sweep_cli(tmp_path, capsys):
    import json

    from pile_drake.cli import main

    out = tmp_path / "sweep.json"
    assert main(["sweep", "--models", "linear,identity", "--targets", "square", "--seeds", "0-1", "--pushes", "2",
                 "--carrots", "30", "--json", str(out), "--no-progress"]) == 0
    data = json.loads(out.read_text())
    assert len(data["runs"]) == 4 and {s["model"] for s in data["summary"]} == {"linear", "identity"}
    assert "linear" in capsys.readouterr().out
