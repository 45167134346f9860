import sys

import pytest

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.loops.core_loop import run_core_loop
from pile_drake.scenario import ClosedLoopScenario


@pytest.mark.parametrize("model", ["linear", "oracle"])
def test_core_loop_matches_the_drake_diagram(model):
    sc = ClosedLoopScenario(model=model, pushes=3, oracle_max_simulated=6)
    sc.pile.count = 30
    core = run_core_loop(sc)
    drake = run_closed_loop(sc, progress=False).result
    # The oracle's candidate subset is seeded by the exact pile-state bytes, which the two
    # loops share only before the first push (they agree to 1e-9 after it).
    compared = 1 if model == "oracle" else len(core["steps"])
    assert [s["action"] for s in core["steps"][:compared]] == [s["action"] for s in drake["steps"][:compared]]
    for a, b in zip(core["steps"][:compared], drake["steps"][:compared]):
        # the two agree to 1e-9 per push; contact chaos grows that over pushes
        assert a["V_true"] == pytest.approx(b["V_true"], rel=1e-3)
    assert set(core) == set(drake)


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
