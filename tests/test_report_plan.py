"""The report's cost model (pile_drake/report/plan.py): every section's tasks counted
before any work, what the work folder holds counted as kept, kept loops pricing the
others of their kind, and the wall time of a map on N workers."""

from __future__ import annotations

import json

import pytest

from pile_drake.report.config import ReportConfig
from pile_drake.report.plan import POOL_START_SECONDS, Batch, Costs, plan_report, render_plan, speedup_bound
from pile_drake.report.studies import STUDIES


def by_title(plans):
    return {p.title: p for p in plans}


def test_every_study_that_runs_is_planned():
    assert all(s.plan is not None for s in STUDIES)


def test_a_plan_counts_every_sections_tasks_before_any_work(tmp_path):
    cfg = ReportConfig.quick()
    plans = by_title(plan_report(cfg, tmp_path / "work", 2))
    assert not (tmp_path / "work").exists()  # planning writes nothing, the letter's mask included
    loops = plans["closed loops"]
    assert loops.tasks == len(cfg.pile_sizes) * len(cfg.loop_models) * cfg.seeds and loops.kept == 0
    assert plans["arm"].tasks == len(cfg.arm_models) * cfg.arm_seeds
    assert plans["generalisation"].tasks == 7 * cfg.generalisation_seeds
    assert plans["datasets"].tasks == -(-cfg.push_pairs // 50) + -(-cfg.test_pairs // 50)  # chunks of 50 pairs
    assert plans["refit"].tasks == 5 * 8 * 2  # per length bin, 8 row blocks a worker
    assert plans["compute"].tasks == 0 and plans["compute"].cpu_seconds > 0  # the head's own work
    assert "training" not in plans  # nothing to train
    assert all(p.cpu_seconds > 0 for p in plans.values())
    # the oracle simulates its candidates: its loops cost the most of the section's
    (oracle_seconds,) = {s for s in loops.batches[0].seconds[: cfg.seeds]}
    assert oracle_seconds == max(loops.batches[0].seconds)
    # the adaptation study fits the multibody pile on the transfer study's pairs: collected once
    (collect,) = [b for b in plans["adaptation"].batches if b.what == "collect multibody pile"]
    assert collect.seconds == () and collect.kept == 1
    assert [b.kept for b in plans["adaptation"].batches if b.what == "fit on multibody pile"] == [1]
    trained = by_title(plan_report(cfg, tmp_path / "work", 2, train=("dvf-original",)))
    assert [b.what for b in trained["training"].batches] == ["collect random", "DVF trainings"]


def test_a_larger_pile_and_a_deeper_plan_cost_more(tmp_path):
    from pile_drake.report.common import scenario

    costs = Costs(tmp_path)
    small, large = (costs.loop(scenario(carrots=n, model="linear", seed=0, pushes=10)) for n in (30, 300))
    assert large > small
    greedy, planned = (
        costs.loop(scenario(carrots=100, model="linear", seed=0, pushes=10, horizon=h, beam=4)) for h in (1, 3)
    )
    assert planned > greedy
    rendered = costs.loop(
        scenario(carrots=100, model="linear", seed=0, pushes=10, plant="multibody", camera="rendered")
    )
    assert rendered > 10 * greedy


def test_a_kept_run_is_not_run_again_and_prices_the_others_of_its_kind(tmp_path):
    from pile_drake.report.cached_runs import keep_run, run_key, slug
    from pile_drake.report.studies import planning

    cfg = ReportConfig(
        name="tiny", planning_horizons=(1,), planning_seeds=2, planning_oracle_seeds=0, planning_compare=()
    )
    cfg.planning_sizes, cfg.planning_targets, cfg.planning_pushes = (100,), (), 10
    work = tmp_path / "work"
    jobs = planning.jobs(cfg, planning.settings(cfg, work / "planning", write=False))
    assert len(jobs) == 2
    before = by_title(plan_report(cfg, work, 2, keys=("planning",)))["planning"]
    assert (before.tasks, before.kept) == (2, 0)
    (_, name, scenario) = jobs[0]
    folder = work / "planning" / "runs"
    folder.mkdir(parents=True)
    # a kept run of that kind took 100 s a push here: the other seed is priced by it
    kept = {"steps": [{"max_piece_displacement": 0.01}] * 10, "wall_seconds": 1000.0, "model": "linear"}
    keep_run(folder / f"{slug(name)}.json", kept, scenario, run_key(scenario))
    after = by_title(plan_report(cfg, work, 2, keys=("planning",)))["planning"]
    assert (after.tasks, after.kept) == (1, 1)
    assert after.cpu_seconds == pytest.approx(1000.0, rel=0.01)
    assert after.cpu_seconds > 100 * before.cpu_seconds / 2
    # a damaged kept run is neither kept nor a price
    (folder / f"{slug(name)}.json").write_text("{not json")
    damaged = by_title(plan_report(cfg, work, 2, keys=("planning",)))["planning"]
    assert (damaged.tasks, damaged.kept) == (2, 0)


def test_collected_chunks_and_a_fitted_model_are_kept(tmp_path):
    from pile_drake.data.dataset import collect
    from pile_drake.report.common import fitted_path, pairs_store

    config, store = pairs_store("push-frame", 6, 5, tmp_path)
    config.chunk = 3

    def planned(config):
        b = Costs(tmp_path).collection("c", config, store)
        return b.kept, len(b.seconds)

    assert planned(config) == (0, 2)
    collect(config, store, progress=False)
    assert planned(config) == (2, 0)
    other, _ = pairs_store("push-frame", 6, 6, tmp_path)  # another seed: the store is not its collection
    other.chunk = 3
    assert planned(other) == (0, 2)
    # a store or fit an earlier step of the plan makes is there for the later ones
    costs = Costs(tmp_path / "elsewhere")
    assert len(costs.collection("c", other, tmp_path / "s.zarr").seconds) == 2
    assert costs.collection("again", other, tmp_path / "s.zarr").kept == 2
    fit = fitted_path(store)
    assert sum(len(b.seconds) for b in Costs(tmp_path).fit("fit", 6, path=fit)) == 5 * 8 * 2
    fit.write_bytes(b"")
    assert [(b.seconds, b.kept) for b in Costs(tmp_path).fit("fit", 6, path=fit)] == [((), 1)]


def test_a_map_is_as_long_as_its_busiest_worker():
    batch = Batch("loops", (3.0, 1.0, 1.0, 1.0))
    assert batch.wall(1) == 6.0
    assert batch.wall(2) == POOL_START_SECONDS + 3.0  # the first worker takes 3, the other the three of 1
    assert batch.wall(64) == POOL_START_SECONDS + 3.0  # no task is split
    assert Batch("head", (3.0, 1.0), head=True).wall(64) == 4.0
    assert Batch("nothing").wall(8) == 0.0


def test_the_plan_reads_as_a_table_with_the_whole_report(tmp_path):
    plans = plan_report(ReportConfig.quick(), tmp_path, 2)
    text = render_plan(plans, 2, "2 workers")
    lines = text.splitlines()
    assert "wall, 2 workers" in lines[0] and "wall, 64 CPUs" in lines[0]
    assert lines[-1].startswith("whole report") and len(lines) == len(plans) + 4
    assert 1 < speedup_bound(plans) < 64  # the oracle's loops and the head's work bound it


def test_report_plan_prints_and_writes_nothing(tmp_path, capsys):
    from pile_drake.cli import main

    work = tmp_path / "work"
    assert main(["report", "--quick", "--plan", "--work", str(work)]) == 0
    out = capsys.readouterr().out
    assert "quick report" in out and "whole report" in out and "closed loops" in out
    assert not work.exists()
    assert main(["report", "--plan", "--render", "x.json"]) == 2
    assert "--plan does not apply with --render" in capsys.readouterr().err
    assert main(["report", "--plan", "--section", "nope", "--work", str(work)]) == 2
    assert "unknown section 'nope'" in capsys.readouterr().err
    # a work folder of another configuration is refused as the report itself would
    work.mkdir()
    (work / "report_config.json").write_text(json.dumps({"name": "full"}))
    assert main(["report", "--quick", "--plan", "--work", str(work)]) == 2
    assert "holds the work of a 'full' report" in capsys.readouterr().err
