"""The report: its bookkeeping, figures and markdown (fast), and the slow end-to-end runs
(the whole tiny report, the transfer, planning and adaptation sections, trained models
inside the run: `python -m pytest -m slow tests/test_report.py`)."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from test_results import fake_run

from pile_drake.foresight.registry import using_models
from pile_drake.loops.results import STUCK_MOVE, summarize_runs
from pile_drake.pile.params import PileParams
from pile_drake.report import common, figures, training
from pile_drake.report.build import build_report, render_report
from pile_drake.report.config import ReportConfig
from pile_drake.report.markdown import markdown
from pile_drake.scenario import BeamSearch, ClosedLoopScenario, RlsAdaptation


def test_letter_mask_is_a_usable_target(tmp_path):
    from pile_drake.task.targets import make_target

    path = common.letter_mask(tmp_path / "S.png")
    mask = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert mask.shape == (256, 256) and 0.05 < (mask > 127).mean() < 0.5
    target = make_target(str(path))
    assert 0.05 < target.fine_mask.mean() < 0.5


def test_figures_are_written(tmp_path):
    runs = {
        "linear": [fake_run("linear", s, [0.05, 0.03, 0.01]) for s in range(2)],
        "oracle": [fake_run("oracle", 0, [0.05, 0.02, 0.004])],
    }
    figures.descent_curves(runs, tmp_path / "d.png", "t")
    figures.delta_v_scatter(runs, tmp_path / "dv.png")
    figures.ranking_bars(
        {
            "linear": {"spearman_mean": 0.8, "regret_mean": 0.001},
            "identity": {"spearman_mean": float("nan"), "regret_mean": 0.01},
        },
        tmp_path / "r.png",
    )
    figures.prediction_bars({"linear": {"mean_frobenius": 1.0, "std_frobenius": 0.5}}, tmp_path / "p.png")
    img = np.full((8, 8), 0.3, np.float32)
    figures.step_response({"linear": img}, img, np.array([0, 0, 0, 0.1]), tmp_path / "s.png")
    for name in ("d", "dv", "r", "p", "s"):
        assert (tmp_path / f"{name}.png").stat().st_size > 2000


def fake_results():
    summary = {
        "linear": summarize_runs([fake_run("linear", 0, [0.05, 0.01])]),
        "oracle": summarize_runs([fake_run("oracle", 0, [0.05, 0.02])]),
    }
    table = {"mean_frobenius": 1.0, "std_frobenius": 0.5, "parameters": "5", "training_pairs": "100", "paper": 1.858}
    arm = {
        **summary["linear"],
        "max_tracking_mm": 1.0,
        "max_speed_ratio": 0.7,
        "unreachable": 0,
        "camera_diff": 0.01,
        "seconds_per_push": 1.2,
    }
    r = {
        "total_seconds": 600.0,
        "seconds": {"datasets": 10.0},
        "datasets": {"push-frame": {"pairs": 100, "seconds": 3.0}, "random": {"pairs": 20, "seconds": 1.0}},
        "prediction": {"pairs": 20, "table": {"linear": table}},
        "lstsq": {
            "length": 0.12,
            "resolution": 16,
            "results": {"nnls": {"mean_frobenius": 1.0, "std_frobenius": 0.1, "fit_seconds": 2.0}},
        },
        "kernels": {"mass_before": 300.0, "mass_after": {"linear": 299.0}},
        "loops": {"50": summary},
        "targets": {"L": summary},
        "compute": {"linear": {"seconds": 0.002, "paper": "1.00 s"}},
        "arm": {"linear": arm},
        "generalisation": {"300 pieces": summary["linear"]},
        "ranking": {"linear": {"spearman_mean": 0.7, "regret_mean": 0.001}},
        "run": {"command": "pile-drake report --quick", "workers": 2, "generated": "2026-01-02 03:04 UTC"},
    }
    return r


def test_markdown_states_how_every_table_was_made():
    r = fake_results()
    md = markdown(ReportConfig.quick(), r)
    assert "`pile-drake report --quick` (quick run)" in md and "10.0 min" in md
    for heading in (
        "Prediction error (the paper's Table 1)",
        "Least squares",
        "Kernels and step response",
        "descent curves",
        "Non-convex targets",
        "Compute per control step",
        "arm and rendered camera",
        "Generalisation",
        "ranks the pushes",
    ):
        assert heading in md
    assert "| linear | 1.000 | 0.500 | 5 | 100 | 1.858 |" in md
    assert "seeds 0-2" in md  # the quick run's 3 initial conditions are stated
    assert "The paper's claims, checked by this run" in md and "the linear model's control step is the cheapest" in md
    bound = next(line for line in md.splitlines() if "the oracle is the upper bound" in line)
    assert "oracle 0.400, best model linear 0.200 | no |" in bound  # it ended higher here: reported, not hidden


def stuck_runs(model, n_stuck, n_good):
    """Runs of ``model``: ``n_stuck`` ending in a stuck streak at 0.8 of the initial
    V_true, ``n_good`` converging to 0.1 with every push moving the pile."""
    idle, push = 0.1 * STUCK_MOVE, [0.1, 0.0, 0.0, 0.2]
    stuck = [
        fake_run(
            model,
            s,
            [0.05, 0.04, 0.04, 0.04, 0.04],
            actions=[[0.0, 0.0, 0.0, 0.04]] + [push] * 3,
            moved=[0.02] + [idle] * 3,
        )
        for s in range(n_stuck)
    ]
    return stuck + [fake_run(model, n_stuck + s, [0.05, 0.02, 0.005]) for s in range(n_good)]


def test_the_stuck_claim_reads_every_studys_loops_per_setup():
    from pile_drake.report import stuck
    from pile_drake.report.markdown import stuck_rows
    from pile_drake.report.studies import loops, transfer

    r = fake_results()
    r["loops"] = {
        "50": {
            "dvf-original": summarize_runs(stuck_runs("dvf-original", 0, 2)),
            "linear": summarize_runs(stuck_runs("linear", 0, 2)),
        }
    }
    row = lambda runs: common.summary_row(runs)  # noqa: E731
    r["transfer"] = {
        "loops": {
            "dvf-original": {
                "pymunk": row(stuck_runs("dvf-original", 0, 1)),
                "multibody": row(stuck_runs("dvf-original", 1, 1)),
            },
            "identity": {"pymunk": row(stuck_runs("identity", 1, 0)), "multibody": row(stuck_runs("identity", 1, 0))},
        }
    }
    ((what, claim, verdict),) = stuck.claim(stuck_rows(r))
    assert what == "DVF-Original gets stuck repeating actions that do not change the scene" and verdict == "yes"
    assert "pymunk: 0/2 runs end stuck, longest streak 0 (other learned models: 0)" in claim
    assert "pymunk, rendered camera: 0/1 runs end stuck, longest streak 0;" in claim  # identity is no learned model
    assert (
        "multibody, rendered camera: 1/2 runs end stuck (final / initial V_true 0.800 against 0.100 for the "
        "rest), longest streak 3"
    ) in claim
    assert "| dvf-original | 0.100 +- 0.000 | 2/2 | 0 (0/2 end stuck) |" in loops.render(
        r["loops"], ReportConfig.quick()
    )
    # a run's own section: the transfer study's stuck table per engine
    table = transfer._stuck_table(r["transfer"]["loops"], ["pymunk", "multibody"])
    assert "| dvf-original | 0 (0/1 end stuck) | 3 (1/2 end stuck: 0.800 against 0.100) |" in table


def test_the_stuck_claim_of_results_kept_before_streaks_were_recorded_is_not_measured():
    r = fake_results()
    old = {
        k: v
        for k, v in summarize_runs(stuck_runs("dvf-original", 1, 1)).items()
        if k not in ("stuck_streaks", "ends_stuck", "stuck")
    }
    r["loops"] = {"50": {"dvf-original": {**old, "max_repeats": 0}}}  # a summary as the report wrote it before
    md = markdown(ReportConfig.quick(), r)
    assert "| DVF-Original gets stuck repeating actions that do not change the scene | not measured" in md
    assert "| dvf-original | 0.450 +- 0.350 | 1/2 | n/a |" in md
    r["loops"] = {"50": {"dvf-original": summarize_runs(stuck_runs("dvf-original", 0, 2))}}
    md = markdown(ReportConfig.quick(), r)
    assert "| pymunk: 0/2 runs end stuck, longest streak 0 (other learned models: 0) | no |" in md
    r["loops"] = {"50": {"linear": summarize_runs(stuck_runs("linear", 0, 1))}}  # no DVF-Original run: no row
    assert "DVF-Original gets stuck" not in markdown(ReportConfig.quick(), r)


def test_every_closed_loop_study_names_the_setup_and_model_of_its_streaks():
    from pile_drake.report.studies import adaptation, arm, planning

    a, b = common.summary_row(stuck_runs("linear", 1, 0)), common.summary_row(stuck_runs("linear", 0, 1))
    table = {"c": {"linear, H=2": a, "dvf-original (H=1)": b}}
    assert planning.stuck({"table": table}) == [("pymunk", "linear", a), ("pymunk", "dvf-original", b)]
    assert planning.stuck(None) == []
    piles = {"multibody pile": {"closed_loop": {"fixed": a, "adapted": b}}, "a pile no longer studied": {}}
    assert adaptation.stuck({"table": piles}) == [("multibody", "linear", a), ("multibody", "linear (adapted)", b)]
    assert arm.stuck({"linear": a}) == [("pymunk, arm and rendered camera", "linear", a)]


def test_every_study_with_text_is_on_the_page_once():
    from pile_drake.report.studies import PAGE, STUDIES

    assert sorted(s.key for s in PAGE) == sorted(s.key for s in STUDIES if s.render)
    assert all(s.key for s in STUDIES if s.render or s.claims or s.alone)


def test_quick_is_smaller_than_full_everywhere():
    q, f = ReportConfig.quick(), ReportConfig.full()
    for name in (
        "push_pairs",
        "test_pairs",
        "seeds",
        "pushes",
        "ranking_actions",
        "arm_seeds",
        "transfer_seeds",
        "transfer_pairs",
        "transfer_test_pairs",
        "transfer_pushes",
    ):
        assert getattr(q, name) < getattr(f, name)
    assert f.seeds == 10 and set(f.pile_sizes) == {50, 200} and "oracle" in f.loop_models


TINY_TRANSFER = dict(
    transfer_models=("identity",),
    transfer_seeds=1,
    transfer_dvf_seeds=1,
    transfer_refit_seeds=1,
    transfer_pushes=1,
    transfer_carrots=15,
    transfer_pairs=5,
    transfer_test_pairs=5,
    transfer_collect_carrots=(10, 15),
)
TINY_BEYOND = dict(
    planning_horizons=(1, 2),
    planning_beam=2,
    planning_seeds=1,
    planning_oracle_seeds=1,
    planning_pushes=2,
    planning_sizes=(60,),
    planning_compare=(("identity", (1, 2), 1, False), ("object-centric", (1,), 1, True)),
    planning_targets=("L",),
    adaptation_seeds=1,
    adaptation_multibody_seeds=1,
    adaptation_pushes=3,
    adaptation_reference_pairs=10,
)


@pytest.mark.slow  # 20 s end to end: the suite's 4 minutes on a loaded machine; run with -m slow
def test_the_transfer_section_runs_alone_into_the_last_report(tmp_path):
    import shutil

    from pile_drake.report.build import build_section

    docs = tmp_path / "docs"
    (docs / "results").mkdir(parents=True)
    shutil.copy(Path(__file__).resolve().parents[1] / "docs" / "results" / "results.json", docs / "results")
    before = json.loads((docs / "results" / "results.json").read_text())
    cfg = ReportConfig(name="tiny", **TINY_TRANSFER)
    md = build_section(cfg, "transfer", docs, tmp_path / "work", workers=1, progress=False).read_text()
    after = json.loads((docs / "results" / "results.json").read_text())
    redone = ("transfer", "seconds", "sections_run_later", "plan", "measured")
    assert {k: v for k, v in after.items() if k not in redone} == {k: v for k, v in before.items() if k not in redone}
    assert after["measured"]["sections"]["transfer"]["tasks"] > 0 and "transfer" in after["plan"]["sections"]
    t = after["transfer"]
    assert set(t["loops"]) == {"identity", "linear (fit on multibody)"}
    assert set(t["loops"]["identity"]) == {"pymunk", "multibody"} and t["loops"]["identity"]["multibody"]["runs"] == 1
    assert set(t["prediction"]) == {
        "identity",
        "linear (shipped)",
        "linear (fit on pymunk)",
        "linear (fit on multibody)",
    }
    assert "Across physics engines" in md and (docs / "results" / "transfer_descent_multibody.png").exists()
    # finished runs are kept: a second run does not run them again
    runs = sorted((tmp_path / "work" / "transfer" / "runs").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in runs]
    build_section(cfg, "transfer", docs, tmp_path / "work", workers=1, progress=False)
    assert [p.stat().st_mtime_ns for p in runs] == stamps
    # a multibody setting changed: the multibody runs are run again, the pymunk ones kept
    from pile_drake.report.cached_runs import run_cached_loops
    from pile_drake.util.executor import LocalExecutor

    def again(job, path):
        return run_cached_loops([(0, path.stem, job)], path.parent, LocalExecutor(1), "again", False)[0][0]

    for path in runs:
        job = json.loads(path.read_text())["scenario"]
        job["multibody"]["substeps"] += 1
        result = again(job, path)
        assert (path.stat().st_mtime_ns == stamps[runs.index(path)]) == (job["plant"] == "pymunk")
        assert result["scenario"]["multibody"]["substeps"] == job["multibody"]["substeps"] or job["plant"] == "pymunk"
    # the multibody fit made again at the same path: the runs of the old fit are run again
    fitted = [p for p in runs if "fit_on_multibody" in p.name]
    assert fitted
    model = Path(json.loads(fitted[0].read_text())["scenario"]["model_path"])
    (pymunk_fit,) = model.parent.glob("linear_pymunk_*.npz")
    for suffix in (".npz", ".json"):  # the pymunk fit put in its place
        if pymunk_fit.with_suffix(suffix).exists():
            model.with_suffix(suffix).write_bytes(pymunk_fit.with_suffix(suffix).read_bytes())
    stamps = [p.stat().st_mtime_ns for p in fitted]
    for path in fitted:
        again(json.loads(path.read_text())["scenario"], path)
    assert all(p.stat().st_mtime_ns != s for p, s in zip(fitted, stamps))
    with pytest.raises(ValueError, match="unknown section"):
        build_section(cfg, "arm", docs, tmp_path / "work")
    with pytest.raises(ValueError, match="run 'pile-drake report' first"):
        build_section(cfg, "transfer", tmp_path / "nowhere", tmp_path / "work")


@pytest.mark.slow
def test_tiny_report_end_to_end(tmp_path):
    cfg = ReportConfig(
        name="tiny",
        push_pairs=100,
        test_pairs=20,
        lstsq_train=10,
        lstsq_test=5,
        lstsq_resolution=8,
        seeds=1,
        pushes=2,
        pile_sizes=(20,),
        loop_models=("linear", "identity", "oracle"),
        target_models=("linear",),
        target_seeds=1,
        target_pushes=2,
        generalisation_seeds=1,
        ranking_states=1,
        ranking_actions=12,
        arm_models=("linear",),
        arm_seeds=1,
        arm_pushes=1,
        oracle_max_simulated=4,
        timing_repeats=1,
        **TINY_TRANSFER,
        **TINY_BEYOND,
    )
    path = build_report(cfg, tmp_path / "docs", tmp_path / "work", workers=1, progress=False, train=("object-centric",))
    md = path.read_text()
    assert "Reproduction report" in md and (tmp_path / "docs" / "results" / "descent_20.png").exists()
    assert "models trained in this run" in md and "object-centric on 100 pairs" in md
    data = json.loads((tmp_path / "docs" / "results" / "results.json").read_text())
    assert set(data["prediction"]["table"]) >= {"identity", "linear", "linear (refit)"}
    assert data["prediction"]["table"]["object-centric"]["training_pairs"] == "100"  # the run's fit was evaluated
    # the header records the cost model's plan and what the run measurably took, per section
    plan, measured = data["plan"], data["measured"]
    assert plan["workers"] == 1 and set(measured["sections"]) <= set(plan["sections"]) | {"training"}
    loops = measured["sections"]["closed loops"]
    assert loops["tasks"] == plan["sections"]["closed loops"]["tasks"] == 3  # one loop a model
    assert 0 < loops["task_seconds"] <= loops["wall_seconds"] and loops["cpu_seconds"] > 0
    assert measured["tasks"] == sum(m["tasks"] for m in measured["sections"].values())
    assert "The cost model projected" in md


def test_train_spec_is_parsed_and_checked():
    assert training.parse_train(None) == () and training.parse_train("") == ()
    assert training.parse_train("all") == training.TRAINABLE
    assert training.parse_train("dvf-affine, linear,linear") == ("dvf-affine", "linear")
    with pytest.raises(ValueError, match="cannot train 'oracle'"):
        training.parse_train("linear,oracle")


@pytest.mark.slow  # 25 s end to end: the suite's 4 minutes; run with -m slow
def test_trained_models_replace_the_shipped_ones_inside_the_run(tmp_path, monkeypatch):
    from pile_drake.foresight import make_model
    from pile_drake.report.studies.data import collect_data
    from pile_drake.util.executor import LocalExecutor

    monkeypatch.delenv("PILE_DRAKE_MODELS", raising=False)
    cfg = ReportConfig(name="tiny", push_pairs=30, test_pairs=4, train_random_pairs=12, train_epochs=1, train_step=1)
    executor = LocalExecutor(1)
    data = collect_data(cfg, tmp_path, executor, False)
    refit = common.refit_models(data["push-frame"], tmp_path, 1, False, executor)
    out = training.train_models(
        ("linear", "object-centric", "dvf-affine", "dvf-original"), cfg, data, refit, tmp_path, executor, False
    )
    assert {k: v["pairs"] for k, v in out["trained"].items()} == {
        "linear": 30,
        "object-centric": 30,
        "dvf-affine": 30,
        "dvf-original": 12,
    }
    shipped = {name: make_model(name) for name in ("linear", "object-centric", "dvf-affine")}
    with using_models(out["dir"]):
        linear = make_model("linear")
        assert linear.metadata["training_set"] == "push-frame_30_s100.zarr"
        assert make_model("object-centric").metadata["fitted_from"] == 30
        assert make_model("dvf-affine").metadata["training_pairs"] == 30
        assert make_model("dvf-original").metadata["training_pairs"] == 12
        assert make_model("linear", resolution=64).resolution == 64  # untrained files are the shipped copies
    # and outside the run the shipped models are back
    assert make_model("object-centric").front_depths.tolist() == shipped["object-centric"].front_depths.tolist()
    assert make_model("dvf-affine").metadata["training_pairs"] == shipped["dvf-affine"].metadata["training_pairs"] != 30


@pytest.mark.slow  # 13 s: the suite's 4 minutes; run with -m slow
def test_a_training_on_workers_without_the_heads_disk_gives_the_same_weights(tmp_path, monkeypatch):
    """A DVF training is a task: on the local pool the worker trains in the head's model
    folder; where it cannot see that disk (Ray), it trains in its own folder and its files
    come back to the head, checkpoints included, bit for bit the same."""
    from pile_drake.report.studies.data import collect_data
    from pile_drake.util.executor import LocalExecutor
    from pile_drake.util.shared_files import by_value, shared_once

    class NoSharedDisk(LocalExecutor):
        shares_disk = False

        def share(self, path):
            return shared_once(self._shared, path, by_value)

    monkeypatch.delenv("PILE_DRAKE_MODELS", raising=False)
    cfg = ReportConfig(name="tiny", push_pairs=10, test_pairs=2, train_random_pairs=8, train_epochs=1, train_step=1)
    data = collect_data(cfg, tmp_path / "data", LocalExecutor(1), False)
    files = {}
    for where, executor in (("shared", LocalExecutor(1)), ("elsewhere", NoSharedDisk(1))):
        out = training.train_models(("dvf-original",), cfg, data, None, tmp_path / where, executor, False)
        assert out["trained"]["dvf-original"]["pairs"] == 8 and out["trained"]["dvf-original"]["seconds"] > 0
        folder = Path(out["dir"])
        files[where] = {  # the weights byte for byte, the sidecars but for their epochs' seconds
            p.relative_to(folder): untimed(json.loads(p.read_text())) if p.suffix == ".json" else p.read_bytes()
            for p in folder.rglob("*")
            if p.is_file() and "dvf_original" in str(p.relative_to(folder))
        }
    assert files["elsewhere"] == files["shared"] and len(files["shared"]) >= 4
    assert any(".ckpt" in str(p) for p in files["elsewhere"])  # its checkpoints came back for a resume
    with pytest.raises(ValueError, match="outside the model folder"):
        training.write_returned_files(tmp_path / "m", {"../escape": b"x"})


def test_markdown_is_rendered_again_from_results_json(tmp_path, capsys):
    from pile_drake.cli import main

    r = fake_results()
    r["config"] = dict(ReportConfig.quick().__dict__)
    results = tmp_path / "docs" / "results" / "results.json"
    results.parent.mkdir(parents=True)
    results.write_text(json.dumps(r, default=str))
    assert main(["report", "--render", str(results)]) == 0 and "results.md" in capsys.readouterr().out
    md = (tmp_path / "docs" / "results.md").read_text()
    assert md == markdown(ReportConfig.quick(), r)
    assert "on 2026-01-02 03:04 UTC" in md and "10.0 min" in md  # the run's time and duration, not now
    results.write_text("{not json")
    with pytest.raises(ValueError, match="is not a report's results.json"):
        render_report(results)
    assert main(["report", "--render", str(tmp_path / "missing.json")]) == 2


def test_a_transfer_run_stopped_by_a_pile_fault_is_kept_and_an_interrupted_one_is_not(tmp_path, monkeypatch):
    from pile_drake.loops import core_loop
    from pile_drake.report.cached_runs import run_cached_loops
    from pile_drake.util.executor import LocalExecutor

    scenario = ClosedLoopScenario(pushes=1).to_dict()
    for result, kept in (
        ({"partial": True}, False),
        ({"partial": True, "fault": {"push": 0}}, True),
        ({"steps": []}, True),
    ):
        monkeypatch.setattr(core_loop, "run_scenario_job", lambda job, r=result: dict(r))
        path = tmp_path / f"run_{len(result)}_{kept}.json"
        run_cached_loops([(0, path.stem, scenario)], tmp_path, LocalExecutor(1), "loops", False)
        assert path.exists() == kept


def test_the_transfer_section_answers_the_papers_question_from_its_table():
    from pile_drake.report.studies.transfer import _paper_question

    def loops(affine_converged):
        def cell(n):
            return {
                "pymunk": {"converged": 10, "runs": 10, "mean": 0.01},
                "multibody": {"converged": n, "runs": 10, "mean": 0.5 if n < 5 else 0.01},
            }

        return {"linear": cell(10), "dvf-affine": cell(affine_converged)}

    assert "DVF-Affine fails where the linear model succeeds" in _paper_question(loops(2), ["pymunk", "multibody"])[0]
    assert "does not fail" in _paper_question(loops(10), ["pymunk", "multibody"])[0]
    assert "does worse" in _paper_question(loops(7), ["pymunk", "multibody"])[0]
    assert _paper_question({"linear": loops(2)["linear"]}, ["pymunk", "multibody"]) == []


def test_the_planning_section_reads_its_own_table():
    from pile_drake.report.studies.planning import _planning_reading

    row = lambda mean, std, ms: {"mean": mean, "std": std, "ms_per_step": ms}  # noqa: E731
    table = {
        "helped": {"linear, H=1": row(0.10, 0.02, 1.0), "linear, H=2": row(0.05, 0.01, 20.0)},
        "within the spread": {"linear, H=1": row(0.10, 0.05, 0.5), "linear, H=3": row(0.07, 0.01, 30.0)},
        "in the target": {"linear, H=1": row(0.008, 0.001, 0.8), "linear, H=2": row(0.001, 0.0, 18.0)},
        "greedy only": {"linear, H=1": row(0.2, 0.0, 1.0)},
    }
    text = _planning_reading(table)[0]
    assert "on 1 of 3 conditions (helped)" in text and "took 18-30 ms against the greedy step's 0.5-1.0 ms" in text
    assert _planning_reading({"greedy only": table["greedy only"]}) == []


def test_the_adaptation_section_reads_its_own_table():
    from pile_drake.report.studies.adaptation import _adaptation_reading

    def pile(adapted, reference, fixed_loop, adapted_loop, converged=(10, 10)):
        loop = lambda mean, n: {"mean": mean, "converged": n, "runs": 10}  # noqa: E731
        return {
            "late": [21, 30],
            "fixed_21_30": 1.0,
            "adapted_21_30": adapted,
            "reference_21_30": reference,
            "closed_loop": {"fixed": loop(fixed_loop, converged[0]), "adapted": loop(adapted_loop, converged[1])},
        }

    text = _adaptation_reading({"a": pile(0.9, 0.95, 0.001, 0.002), "b": pile(0.8, 0.7, 0.2, 0.1)})[0]
    assert "by -20% to -10%" in text and "by -30% to -5%" in text and "on 1 of 2 piles" in text
    assert "worse than the fixed one on no pile" in text  # 0.001 against 0.002: both in the target
    text = _adaptation_reading({"a": pile(0.9, 0.95, 0.05, 0.2), "b": pile(0.9, 0.95, 0.1, 0.1, converged=(10, 9))})[0]
    assert "worse than the fixed one on a, b" in text
    assert _adaptation_reading({}) == []


@pytest.mark.slow  # 40 s end to end: the suite's 4 minutes; run with -m slow
def test_the_planning_and_adaptation_sections_run_alone_into_the_last_report(tmp_path, monkeypatch):
    import shutil

    from pile_drake.report.build import build_section
    from pile_drake.report.studies import adaptation

    # the multibody pile and 300 carrots cost minutes: two small pymunk piles stand in
    monkeypatch.setattr(
        adaptation,
        "PILES",
        {
            "friction 0.2": (PileParams(count=40, friction=0.2), "pymunk", 0.0),
            "sized": (PileParams(count=60), "pymunk", 0.6),
        },
    )
    docs = tmp_path / "docs"
    (docs / "results").mkdir(parents=True)
    shutil.copy(Path(__file__).resolve().parents[1] / "docs" / "results" / "results.json", docs / "results")
    cfg = ReportConfig(name="tiny", **TINY_BEYOND)
    build_section(cfg, "planning", docs, tmp_path / "work", workers=1, progress=False)
    md = build_section(cfg, "adaptation", docs, tmp_path / "work", workers=1, progress=False).read_text()
    after = json.loads((docs / "results" / "results.json").read_text())
    table = after["planning"]["table"]
    assert set(table) == {"60 carrots, sized square", "target L, 100 carrots"}
    assert set(table["60 carrots, sized square"]) == {
        "linear, H=1",
        "linear, H=2",
        "identity (H=1)",
        "identity (H=2)",
        "object-centric (H=1)",
        "oracle (H=1)",
    }
    assert "object-centric (H=1)" not in table["target L, 100 carrots"]  # on the sized squares only
    assert all(c["runs"] == 1 for rows in table.values() for c in rows.values())
    runs = [json.loads(p.read_text()) for p in (tmp_path / "work" / "planning" / "runs").glob("*.json")]
    assert {(r["model"], r["horizon"]) for r in runs} == {
        ("linear", 1),
        ("linear", 2),
        ("identity", 1),
        ("identity", 2),
        ("object-centric", 1),
        ("oracle", 1),
    }
    assert all(r["target_scale"] > 0.5 for r in runs if r["target"] == "square")
    a = after["adaptation"]["table"]["friction 0.2"]
    assert a["closed_loop"]["adapted"]["runs"] == a["closed_loop"]["fixed"]["runs"] == 1
    assert a["fixed_1_3"] > 0 and a["adapted_1_3"] > 0
    # the reference, fitted on the pile's own pairs, is scored on the same pushes
    assert a["reference_pairs"] == 10 and a["reference_1_3"] > 0 and a["reference_1_3"] != a["fixed_1_3"]
    assert (tmp_path / "work" / "adaptation" / "friction_0.2_push-frame_10_s500.zarr").is_dir()
    assert "Planning several pushes ahead" in md and "Online adaptation" in md
    # added to a run from before the cost model: its header sets the two sections' plan against their times
    assert "for the 2 sections measured here" in md
    assert set(after["measured"]["sections"]) == set(after["plan"]["sections"]) == {"planning", "adaptation"}
    assert "plans the same way (here: identity)" in md and "reference, last 10 pushes" in md
    assert (docs / "results" / "adaptation.png").exists() and (docs / "results" / "planning_0.png").exists()


def test_a_cached_run_keeps_its_key_while_new_features_are_off():
    from pile_drake.report.cached_runs import run_key

    greedy = ClosedLoopScenario().to_dict()
    old = {
        k: v
        for k, v in greedy.items()
        if k not in ("horizon", "beam", "adapt", "adapt_forgetting", "adapt_prior", "adapt_reference", "target_fill")
    }
    old.pop("multibody")
    assert run_key(greedy) == old  # as keyed before planning and adaptation existed
    planned = ClosedLoopScenario(planner=BeamSearch()).to_dict()
    assert run_key(planned) != run_key(greedy) and run_key(planned)["beam"] == 4
    adapting = ClosedLoopScenario(adaptation=RlsAdaptation()).to_dict()
    assert run_key(adapting)["adapt_prior"] == 0.1
    assert "adapt_reference" not in run_key(adapting)  # the runs adapting before it existed keep their keys


def test_a_run_kept_before_its_pushes_recorded_what_the_page_reads_is_run_again(tmp_path):
    from pile_drake.report.cached_runs import keep_run, kept_run, run_key

    scenario = ClosedLoopScenario(pushes=2).to_dict()
    key = run_key(scenario)
    step = {"k": 0, "V_true": 1.0, "max_piece_displacement": 0.004}
    keep_run(tmp_path / "now.json", {"steps": [step, {**step, "k": 1}]}, scenario, key)
    assert kept_run(tmp_path / "now.json", key)["steps"][1]["k"] == 1
    # kept before the stuck streaks were measured: its stuck cell would read n/a
    old = {k: v for k, v in step.items() if k != "max_piece_displacement"}
    keep_run(tmp_path / "old.json", {"steps": [old]}, scenario, key)
    assert kept_run(tmp_path / "old.json", key) is None
    keep_run(tmp_path / "odd.json", {"steps": "garbled"}, scenario, key)
    assert kept_run(tmp_path / "odd.json", key) is None
    assert kept_run(tmp_path / "now.json", {**key, "seed": 1}) is None  # another run's


def test_an_interrupted_report_keeps_the_studies_that_finished(tmp_path, monkeypatch):
    """Ctrl-C after one study: its numbers go to results.partial.json, marked partial, and
    the last complete results.json is left as it was."""
    from pile_drake.report import build

    def two_studies(ctx, timer, done):
        done["data"] = {"pairs": 12}
        raise KeyboardInterrupt

    monkeypatch.setattr(build, "_run_studies", two_studies)
    (tmp_path / "out" / "results").mkdir(parents=True)
    complete = tmp_path / "out" / "results" / "results.json"
    complete.write_text('{"kept": true}')
    path = build_report(ReportConfig.quick(), tmp_path / "out", tmp_path / "work", workers=1, progress=False)
    assert path.name == "results.partial.json"
    kept = json.loads(path.read_text())
    assert kept["partial"] is True and kept["data"] == {"pairs": 12}
    assert json.loads(complete.read_text()) == {"kept": True}


def test_a_work_folder_of_another_configuration_is_refused_before_any_work(tmp_path, capsys):
    from pile_drake.cli import main
    from pile_drake.report.build import WORK_CONFIG, claim_work

    work = tmp_path / "work"
    claim_work(work, ReportConfig.quick())
    claim_work(work, ReportConfig.quick())  # the same configuration resumes
    (work / "push-frame_400_s100.zarr").mkdir()  # what the quick run had collected
    before = sorted(p.name for p in work.iterdir())
    code = main(["report", "--work", str(work), "--out", str(tmp_path / "docs"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "holds the work of a 'quick' report, not of this 'full' one" in err and "push_pairs" in err
    assert sorted(p.name for p in work.iterdir()) == before and not (tmp_path / "docs").exists()
    (work / WORK_CONFIG).write_text("{not json")
    with pytest.raises(ValueError, match="damaged"):
        claim_work(work, ReportConfig.quick())


@pytest.mark.slow  # two runs of two sections, one on a local Ray: minutes
def test_sections_on_ray_give_the_local_pools_numbers(tmp_path, monkeypatch):
    """The planning and adaptation sections (closed loops with a fitted reference model
    each, collections and NNLS fits) on a local Ray and on the local pool: the same
    numbers, all but the wall-clock times."""
    import shutil

    import ray

    from pile_drake.report.build import build_section
    from pile_drake.report.studies import adaptation

    monkeypatch.setattr(adaptation, "PILES", {"friction 0.2": (PileParams(count=40, friction=0.2), "pymunk", 0.0)})
    cfg = ReportConfig(name="tiny", **TINY_BEYOND)

    def numbers(where, **executor):
        docs = tmp_path / where / "docs"
        (docs / "results").mkdir(parents=True)
        shutil.copy(Path(__file__).resolve().parents[1] / "docs" / "results" / "results.json", docs / "results")
        for section in ("planning", "adaptation"):
            build_section(cfg, section, docs, tmp_path / where / "work", progress=False, **executor)
        after = json.loads((docs / "results" / "results.json").read_text())
        return untimed({k: after[k] for k in ("planning", "adaptation")})

    local = numbers("local", workers=1)
    try:
        on_ray = numbers("ray", workers=2, ray_address="local")
    finally:
        ray.shutdown()
    assert on_ray == local


@pytest.mark.slow  # a minute: Ray's start and two small sections
def test_a_section_on_ray_finishes_with_the_same_numbers_when_a_worker_is_killed(tmp_path, monkeypatch):
    """SIGKILL a Ray worker in the middle of a closed loop of the planning section: Ray
    runs the lost task again and the section's numbers are the local pool's."""
    import os
    import shutil
    import signal
    import threading
    import time

    import ray

    from pile_drake.report.build import build_section

    cfg = ReportConfig(name="tiny", **TINY_BEYOND)
    killed = []

    def section(where, **executor):
        docs = tmp_path / where / "docs"
        (docs / "results").mkdir(parents=True)
        shutil.copy(Path(__file__).resolve().parents[1] / "docs" / "results" / "results.json", docs / "results")
        build_section(cfg, "planning", docs, tmp_path / where / "work", progress=False, **executor)
        return untimed(json.loads((docs / "results" / "results.json").read_text())["planning"])

    def busy_workers():
        """Ray's workers running a task (its process title names the task's function)."""
        pids = []
        for proc in Path("/proc").iterdir():
            try:
                if proc.name.isdigit() and b"ray::_timed_call" in (proc / "cmdline").read_bytes():
                    pids.append(int(proc.name))
            except OSError:
                continue
        return pids

    def kill_one(stop):
        while not stop.is_set():
            pids = busy_workers()
            if pids:
                time.sleep(0.5)  # mid-task
                try:
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                    return
                except ProcessLookupError:
                    continue
            time.sleep(0.05)

    local = section("local", workers=1)
    stop = threading.Event()
    killer = threading.Thread(target=kill_one, args=(stop,), daemon=True)
    killer.start()
    try:
        on_ray = section("ray", workers=2, ray_address="local")
    finally:
        stop.set()
        ray.shutdown()
    assert killed, "no Ray worker was seen running a task"
    assert on_ray == local


def untimed(x):
    """``x`` (a result, as its JSON reads) without its wall-clock figures, the only numbers
    a rerun changes."""
    x = json.loads(json.dumps(x))
    return _untimed(x)


def _untimed(x):
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if not timed(k)}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def timed(key: str) -> bool:
    """A wall-clock figure's key: ``seconds`` or milliseconds (``ms_per_step``)."""
    return "seconds" in key or key.startswith("ms_") or key.endswith("_ms")
