import pytest

from pile_drake.loops.results import (
    finite_or_none,
    group_runs,
    longest_stuck_streak,
    run_result,
    step_record,
    summarize_runs,
    summary_line,
)
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.scenario_parts import make_actions


def fake_run(model, seed, v_true, actions=None, v=None):
    actions = actions or [[0.0, 0.0, 0.0, 0.04]] * (len(v_true) - 1)
    v = v or v_true
    return {
        "model": model,
        "seed": seed,
        "target": "square",
        "carrots": 100,
        "initial": {"V": v[0], "V_true": v_true[0], "coverage": 0.2},
        "steps": [
            {
                "k": k,
                "action": a,
                "V": v[k + 1],
                "V_true": v_true[k + 1],
                "predicted_V": v[k + 1] * 0.9,
                "control_seconds": 0.01 * (k + 1),
            }
            for k, a in enumerate(actions)
        ],
        "final": {"V": v[-1], "V_true": v_true[-1], "coverage": 0.9},
    }


def test_summaries_count_convergence_and_stuck_streaks():
    good = fake_run("linear", 0, [0.05, 0.03, 0.01, 0.005])
    stuck = fake_run("dvf-original", 0, [0.05, 0.049, 0.049, 0.049, 0.049], actions=[[0.1, 0, 0, 0.2]] * 4)
    s = summarize_runs([good])
    assert s["converged"] == 1 and s["mean"] == pytest.approx(0.1) and s["max_repeats"] == 0
    assert s["median_control_seconds"] == pytest.approx(0.02)
    t = summarize_runs([stuck])
    assert t["converged"] == 0 and t["max_repeats"] == 3
    assert summarize_runs([good], converge_at=0.05)["converged"] == 0


def test_repeats_after_convergence_are_not_stuck():
    done = fake_run("dvf-original", 0, [0.05, 0.005, 0.005, 0.005, 0.005], actions=[[0.1, 0, 0, 0.2]] * 4)
    assert summarize_runs([done])["max_repeats"] == 0


def test_a_result_holds_the_header_the_steps_and_the_final_state():
    sc = ClosedLoopScenario(model="identity", seed=4, pushes=2)
    initial = {"V": 0.05, "V_true": 0.06, "coverage": 0.1}
    steps = [
        step_record(k, [0.0, 0.1, 0.0, 0.04], {"V": v, "V_true": v, "coverage": 0.2}, float("inf"), 0.001)
        for k, v in enumerate([0.04, 0.03])
    ]
    r = run_result(sc, "identity", make_actions(sc), initial, steps, 0, 1.5)
    assert (r["model"], r["seed"], r["carrots"], r["actions_in_grid"]) == ("identity", 4, 100, 3240)
    assert r["final"] == {"V": 0.03, "V_true": 0.03, "coverage": 0.2, "carrots_off_board": 0}
    assert steps[0]["predicted_V"] is None and steps[1]["k"] == 1  # an infinite prediction is JSON null
    no_pushes = run_result(sc, "identity", make_actions(sc), initial, [], 0, 0.0)
    assert no_pushes["final"]["V_true"] == 0.06
    assert "identity seed 4: V_true 0.0600 -> 0.0300 m (50.0% of initial)" in summary_line(r)
    assert finite_or_none(float("nan")) is None and finite_or_none(2) == 2.0


def test_runs_group_by_model_and_target_in_first_seen_order():
    runs = [
        fake_run("linear", 0, [0.05, 0.01]),
        fake_run("oracle", 0, [0.05, 0.01]),
        fake_run("linear", 1, [0.05, 0.02]),
    ]
    groups = group_runs(runs, "model", "target")
    assert list(groups) == [("linear", "square"), ("oracle", "square")]
    assert [r["seed"] for r in groups[("linear", "square")]] == [0, 1]
    assert longest_stuck_streak(runs[0]) == 0


def test_a_pile_that_starts_inside_the_target_has_no_ratio_to_divide_by():
    from pile_drake.loops.results import final_ratio, summarize_runs, summary_line

    def run(v0, v1):
        return {
            "model": "linear",
            "seed": 0,
            "initial": {"V_true": v0, "coverage": 1.0},
            "final": {"V_true": v1, "coverage": 1.0},
            "steps": [],
            "wall_seconds": 0.1,
        }

    inside, pushed_out, normal = run(0.0, 0.0), run(0.0, 0.01), run(0.04, 0.01)
    assert [final_ratio(r) for r in (inside, pushed_out, normal)] == [0.0, None, 0.25]
    s = summarize_runs([inside, pushed_out, normal])
    assert s["ratios"] == [0.0, None, 0.25] and s["mean"] == 0.125 and s["converged"] == 1
    assert summarize_runs([pushed_out])["mean"] is None
    assert "inside the target from the start" in summary_line(inside)
    assert "started inside the target" in summary_line(pushed_out)
