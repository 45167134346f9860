import numpy as np
import pytest

from pile_drake.loops.results import (
    SAME_ACTION,
    STUCK_END,
    STUCK_MOVE,
    ends_stuck,
    finite_or_none,
    group_runs,
    longest_stuck_streak,
    max_piece_displacement,
    run_result,
    step_record,
    stuck_statistics,
    stuck_streaks,
    summarize_runs,
    summary_line,
)
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.scenario_parts import make_actions


def fake_run(model, seed, v_true, actions=None, v=None, moved=0.05):
    """A run's result: ``v_true`` initial then after each push; ``moved``: how far each
    push moved the pile (m; one value for all, a list per push, None: not recorded, as
    in runs kept from before it was)."""
    actions = actions or [[0.0, 0.0, 0.0, 0.04]] * (len(v_true) - 1)
    v = v or v_true
    moved = moved if isinstance(moved, list) else [moved] * len(actions)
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
                **({} if moved[k] is None else {"max_piece_displacement": moved[k]}),
            }
            for k, a in enumerate(actions)
        ],
        "final": {"V": v[-1], "V_true": v_true[-1], "coverage": 0.9},
    }


IDLE = 0.1 * STUCK_MOVE  # a push that left every piece where it was (settling creep)
PUSH = [0.1, 0.0, 0.0, 0.2]


def test_summaries_count_convergence():
    good = fake_run("linear", 0, [0.05, 0.03, 0.01, 0.005])
    s = summarize_runs([good])
    assert s["converged"] == 1 and s["mean"] == pytest.approx(0.1)
    assert s["median_control_seconds"] == pytest.approx(0.02)
    assert summarize_runs([good], converge_at=0.05)["converged"] == 0


def test_a_repeated_push_that_moves_nothing_is_a_stuck_streak():
    stuck = fake_run("dvf-original", 0, [0.05] * 5, actions=[PUSH] * 4, moved=IDLE)
    assert stuck_streaks(stuck) == [1, 2, 3, 4]
    assert longest_stuck_streak(stuck) == 4 and ends_stuck(stuck)
    # a push repeated to round-off is the same push
    nearly = [[a + 0.1 * SAME_ACTION * k for a in PUSH] for k in range(4)]
    assert longest_stuck_streak(fake_run("dvf-original", 0, [0.05] * 5, actions=nearly, moved=IDLE)) == 4


def test_a_repeated_push_that_moves_the_pile_is_not_stuck():
    # V_true unchanged (the pieces moved inside the target's distance), yet the scene changed
    busy = fake_run("linear", 0, [0.05] * 5, actions=[PUSH] * 4, moved=10 * STUCK_MOVE)
    assert stuck_streaks(busy) == [0, 0, 0, 0] and longest_stuck_streak(busy) == 0 and not ends_stuck(busy)
    # one push in the middle that moved the pile breaks the streak
    broken = fake_run("linear", 0, [0.05] * 5, actions=[PUSH] * 4, moved=[IDLE, IDLE, 0.02, IDLE])
    assert stuck_streaks(broken) == [1, 2, 0, 1]


def test_different_pushes_that_move_nothing_are_no_streak():
    other = [0.0, 0.1, 1.0, 0.2]
    wander = fake_run("identity", 0, [0.05] * 5, actions=[PUSH, other, PUSH, other], moved=IDLE)
    assert stuck_streaks(wander) == [1, 1, 1, 1] and not ends_stuck(wander)


def test_a_run_ends_stuck_only_when_its_last_pushes_are_one_streak():
    def run(moved):
        return fake_run("dvf-original", 0, [0.05] * (len(moved) + 1), actions=[PUSH] * len(moved), moved=moved)

    early = run([IDLE] * STUCK_END + [0.02])
    assert longest_stuck_streak(early) == STUCK_END and not ends_stuck(early)
    assert not ends_stuck(run([0.02] + [IDLE] * (STUCK_END - 1)))  # too short a streak at the end
    assert ends_stuck(run([0.02] + [IDLE] * STUCK_END))
    assert ends_stuck(run([])) is False  # no pushes, nothing stuck


def test_repeats_after_convergence_are_not_stuck():
    done = fake_run(
        "dvf-original", 0, [0.05, 0.005, 0.005, 0.005, 0.005], actions=[PUSH] * 4, moved=[0.02] + [IDLE] * 3
    )
    assert stuck_streaks(done) == [0, 0, 0, 0] and not summarize_runs([done])["ends_stuck"][0]


def test_runs_kept_before_the_displacement_was_recorded_have_no_streaks():
    old = fake_run("dvf-original", 0, [0.05] * 5, actions=[PUSH] * 4, moved=None)
    assert stuck_streaks(old) is None and longest_stuck_streak(old) is None and ends_stuck(old) is None
    s = summarize_runs([old])
    assert s["stuck_streaks"] == [None] and s["stuck"] == {
        "known": 0,
        "longest": None,
        "end_stuck": 0,
        "ratio_stuck": None,
        "ratio_rest": None,
    }


def test_summaries_compare_the_runs_that_end_stuck_with_the_rest():
    stuck = fake_run(
        "dvf-original",
        0,
        [0.05, 0.04] + [0.04] * 4,
        actions=[[0.0, 0.0, 0.0, 0.04]] + [PUSH] * 4,
        moved=[0.02] + [IDLE] * 4,
    )
    good = fake_run("dvf-original", 1, [0.05, 0.03, 0.005])
    old = fake_run("dvf-original", 2, [0.05, 0.05], moved=None)
    s = summarize_runs([stuck, good, old])
    assert s["stuck_streaks"] == [4, 0, None] and s["ends_stuck"] == [True, False, None]
    assert s["stuck"]["known"] == 2 and s["stuck"]["longest"] == 4 and s["stuck"]["end_stuck"] == 1
    assert s["stuck"]["ratio_stuck"] == pytest.approx(0.8) and s["stuck"]["ratio_rest"] == pytest.approx(0.1)
    only_good = summarize_runs([good])["stuck"]
    assert only_good["ratio_stuck"] is None and only_good["ratio_rest"] == pytest.approx(0.1)
    # per-run lists of several summaries joined: the statistics of all their runs
    other = summarize_runs([stuck])
    joined = stuck_statistics(
        s["stuck_streaks"] + other["stuck_streaks"],
        s["ends_stuck"] + other["ends_stuck"],
        s["ratios"] + other["ratios"],
    )
    assert joined["known"] == 3 and joined["end_stuck"] == 2 and joined["ratio_stuck"] == pytest.approx(0.8)
    with pytest.raises(ValueError, match="not the same runs"):
        stuck_statistics([1], [], [0.5])


def test_the_displacement_of_a_push_is_its_farthest_moved_piece():
    before = [[0.0, 0.0, 0.0], [0.1, 0.1, 1.0]]
    after = [[0.003, 0.004, 2.0], [0.1, 0.1, 1.0]]  # a turn in place moves no centroid
    assert max_piece_displacement(before, after) == pytest.approx(0.005)
    assert max_piece_displacement(np.zeros((0, 3)), np.zeros((0, 3))) == 0.0
    with pytest.raises(ValueError, match="not the same pieces"):
        max_piece_displacement(before, after[:1])


def test_a_result_holds_the_header_the_steps_and_the_final_state():
    sc = ClosedLoopScenario(model="identity", seed=4, pushes=2)
    initial = {"V": 0.05, "V_true": 0.06, "coverage": 0.1}
    steps = [
        step_record(k, [0.0, 0.1, 0.0, 0.04], {"V": v, "V_true": v, "coverage": 0.2}, float("inf"), 0.001, 0.02)
        for k, v in enumerate([0.04, 0.03])
    ]
    r = run_result(sc, "identity", make_actions(sc), initial, steps, 0, 1.5)
    assert (r["model"], r["seed"], r["carrots"], r["actions_in_grid"]) == ("identity", 4, 100, 3240)
    assert r["final"] == {"V": 0.03, "V_true": 0.03, "coverage": 0.2, "carrots_off_board": 0}
    assert steps[0]["predicted_V"] is None and steps[1]["k"] == 1  # an infinite prediction is JSON null
    assert steps[0]["max_piece_displacement"] == 0.02
    unknown = step_record(0, [0.0, 0.1, 0.0, 0.04], {"V": 0.1, "V_true": None, "coverage": None}, 0.1, 0.001)
    assert unknown["max_piece_displacement"] is None  # a real robot: nobody knows the pile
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
