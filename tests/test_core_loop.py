import sys

import pytest

from pile_drake.loops.core_loop import run_core_loop
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.pile.params import PileParams
from pile_drake.scenario import BeamSearch, ClosedLoopScenario, Greedy, MultibodyPile, NoAdaptation, RlsAdaptation
from pile_drake.scenario_parts import fitting_scale


def without_timings(result: dict) -> dict:
    result = dict(result, steps=[{k: v for k, v in s.items() if k != "control_seconds"} for s in result["steps"]])
    result.pop("wall_seconds")
    return result


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_sweep_reproduces_the_drake_diagram_bit_for_bit(seed):
    """30 pushes: every action, V, V_true and coverage equal to the last bit (the core loop
    updates the pile with the poses as the plant receives them, at the same cycle times)."""
    sc = ClosedLoopScenario(model="linear", seed=seed, pushes=30, pile=PileParams(count=60))
    core = run_core_loop(sc)
    drake = run_closed_loop(sc, progress=False).result
    assert without_timings(core) == without_timings(drake)


def test_on_the_multibody_pile_too():
    """Its step is a pure function of the state, so the two loops agree on it as well (the
    diagram loop adds the pile's rest and layer figures)."""
    sc = ClosedLoopScenario(model="linear", seed=5, pushes=3, plant=MultibodyPile(), pile=PileParams(count=30))
    core = without_timings(run_core_loop(sc))
    drake = without_timings(run_closed_loop(sc, progress=False).result)
    drake["steps"] = [{k: v for k, v in s.items() if k not in ("max_piece_speed", "layers")} for s in drake["steps"]]
    assert core == drake and core["plant"] == "multibody"


def test_the_oracle_too_with_its_state_seeded_random_subset():
    # The random subset is seeded by the pile state's bytes: equal only if the states are.
    sc = ClosedLoopScenario(
        model="oracle", pushes=4, oracle_max_simulated=6, oracle_proposal="random", pile=PileParams(count=30)
    )
    assert without_timings(run_core_loop(sc)) == without_timings(run_closed_loop(sc, progress=False).result)


def test_sweep_workers_do_not_import_drake():
    code = (
        "import sys; from pile_drake.loops.core_loop import run_scenario_job; "
        "from pile_drake.scenario import ClosedLoopScenario; "
        "from pile_drake.pile.params import PileParams; "
        "sc = ClosedLoopScenario(model='identity', pushes=1, pile=PileParams(count=20)); "
        "run_scenario_job(sc.to_dict()); print('pydrake' in sys.modules)"
    )
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_sweep_cli(tmp_path, capsys):
    import json

    from pile_drake.cli import main

    out = tmp_path / "sweep.json"
    assert (
        main(
            [
                "sweep",
                "--models",
                "linear,identity",
                "--targets",
                "square",
                "--seeds",
                "0-1",
                "--pushes",
                "2",
                "--carrots",
                "30",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert len(data["runs"]) == 4 and {s["model"] for s in data["summary"]} == {"linear", "identity"}
    assert "linear" in capsys.readouterr().out


def test_a_planned_loop_on_a_sized_target_agrees_with_the_diagram_and_says_how_it_planned():
    """Horizon 2 on 150 carrots in a square sized to 60% fill: both loops plan the same
    pushes, and the result records the plan and the target's scale."""
    sc = ClosedLoopScenario(
        model="linear",
        seed=4,
        pushes=4,
        planner=BeamSearch(horizon=2, beam=3),
        target_fill=0.6,
        pile=PileParams(count=150),
    )
    core = run_core_loop(sc)
    assert without_timings(core) == without_timings(run_closed_loop(sc, progress=False).result)
    assert core["horizon"] == 2 and core["beam"] == 3 and core["target_scale"] == pytest.approx(fitting_scale(sc))
    greedy = run_core_loop(sc.replace(planner=Greedy()))
    assert greedy["horizon"] == 1 and greedy["beam"] == 1
    assert [s["action"] for s in greedy["steps"]] != [s["action"] for s in core["steps"]]


def test_sweep_plans_and_sizes_its_targets(tmp_path):
    import json

    from pile_drake.cli import main

    out = tmp_path / "sweep.json"
    assert (
        main(
            [
                "sweep",
                "--models",
                "linear",
                "--seeds",
                "0",
                "--pushes",
                "2",
                "--carrots",
                "200",
                "--target-fill",
                "0.6",
                "--horizon",
                "2",
                "--beam",
                "2",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    run = json.loads(out.read_text())["runs"][0]
    assert run["horizon"] == 2 and run["beam"] == 2 and run["target_scale"] > 1.3


def test_an_adapting_loop_agrees_with_the_diagram_and_learns():
    """The model learns from each push in both loops alike (the diagram's controller keeps
    the last image in its Context); its pushes part from the fixed model's."""
    sc = ClosedLoopScenario(
        model="linear", seed=2, pushes=6, adaptation=RlsAdaptation(), pile=PileParams(count=80, friction=0.2)
    )
    core = run_core_loop(sc)
    assert without_timings(core) == without_timings(run_closed_loop(sc, progress=False).result)
    fixed = run_core_loop(sc.replace(adaptation=NoAdaptation()))
    assert core["adapt"] and not fixed["adapt"]
    assert [s["predicted_V"] for s in core["steps"][1:]] != [s["predicted_V"] for s in fixed["steps"][1:]]


def test_an_interrupted_job_stops_the_jobs_after_it(monkeypatch):
    """With one worker the runs of a sweep or a report section run in this process: an
    interrupt mid-run must stop them, not become a partial result and the next run."""
    from pile_drake.loops import core_loop

    job = ClosedLoopScenario(pushes=1).to_dict()
    monkeypatch.setattr(core_loop, "run_core_loop", lambda sc: {"partial": True, "steps": []})
    with pytest.raises(KeyboardInterrupt, match="interrupted after 0 pushes of seed 0"):
        core_loop.run_scenario_job(job)
    faulted = {"partial": True, "fault": {"push": 0}, "steps": []}
    monkeypatch.setattr(core_loop, "run_core_loop", lambda sc: dict(faulted))
    assert core_loop.run_scenario_job(job) == faulted  # a pile fault is a result
