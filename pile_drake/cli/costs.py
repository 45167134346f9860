"""What a closed-loop command will cost, said before it starts: the runs of a sweep, the
candidate pushes a plan scores per decision, and a time estimate made of per-unit costs
measured once (loops/costs.py). Large work is announced; work beyond a bound that a normal use
never meets is refused (exit 2) unless ``--accept-cost`` confirms it, so that a slip of
the keyboard (``--seeds 0-99999``, ``--beam 1000``) stops in a second, not in a day."""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..loops.costs import decision_candidates, duration, run_seconds

#: Announce a command whose estimate is above a minute, or a plan that scores more
#: candidates than ten times the default one (horizon 2, beam 4: 16,200).
ANNOUNCE_SECONDS = 60.0
ANNOUNCE_CANDIDATES = 100_000
#: Refuse, unless confirmed, an estimate above an hour: the paper's sweeps (10 seeds of
#: 30 pushes per model and target) take minutes with the image models and a quarter of an
#: hour with the oracle; a DVF sweep of 10 seeds (2.4 h on one worker) is worth the flag.
#: The report's full run is its own command.
BOUND_SECONDS = 3600.0
#: Refuse, unless confirmed, a plan above 10 million candidates per decision: about 20 s
#: a push with the fastest scorer (linear), 17 h with a DVF model, whatever the run's
#: length; the report plans at most 3 pushes deep with a beam of 4 (29,160).
BOUND_CANDIDATES = 10_000_000

ACCEPT_FLAG = "--accept-cost"


@dataclass(frozen=True)
class Cost:
    """The size of a command's work. ``runs`` closed loops of ``pushes`` pushes each, on
    ``workers`` at once (None: an unknown number, a Ray cluster's), deciding each push by
    scoring ``candidates`` pushes; ``seconds`` the estimated wall time (s), None where
    nothing measured applies (the arm)."""

    what: str
    runs: int
    pushes: int
    candidates: int
    seconds: float | None
    workers: int | None


def plural(n: int, word: str) -> str:
    """``n`` and ``word``, in the plural unless ``n`` is 1: "1 run", "100,000 runs", "3 pushes"."""
    return f"{n:,} {word if n == 1 else word + ('es' if word.endswith('sh') else 's')}"


def sweep_workers(workers: int, ray_address: str | None, runs: int) -> int | None:
    """The runs a sweep runs at once: the local pool's workers; a local Ray's CPUs (its
    ``--workers``, else every core); None on a Ray cluster, whose cores are known only once
    joined (the estimate is then one core's work)."""
    if ray_address and ray_address != "local":
        return None
    if ray_address == "local" and workers <= 1:
        workers = os.cpu_count() or 1
    return max(1, min(workers, runs))


def describe(cost: Cost) -> str:
    """One line: the work and its estimate."""
    text = cost.what
    if cost.candidates > ANNOUNCE_CANDIDATES:
        text += f"; {cost.candidates:,} candidate pushes scored per decision"
    if cost.seconds is not None:
        if cost.workers is None:
            text += f"; about {duration(cost.seconds)} of one core's work (a Ray cluster divides it by its cores)"
        else:
            text += f"; about {duration(cost.seconds)} on {cost.workers} worker{'s' * (cost.workers > 1)}"
    return text


def check_cost(cost: Cost, accept: bool, bound_seconds: float | None = None, bound_candidates: int | None = None):
    """Before the work: ValueError (exit 2, one line with the estimate and the flag that
    confirms it) when ``cost`` is beyond either bound (default :data:`BOUND_SECONDS`, s,
    and :data:`BOUND_CANDIDATES`) and ``accept`` is False. Returns the line to print
    before the work starts when the work is large, else None."""
    bound_seconds = BOUND_SECONDS if bound_seconds is None else bound_seconds
    bound_candidates = BOUND_CANDIDATES if bound_candidates is None else bound_candidates
    over_time = cost.seconds is not None and cost.seconds > bound_seconds
    over_plan = cost.candidates > bound_candidates
    if (over_time or over_plan) and not accept:
        beyond = (
            f"more than the {bound_candidates:,} candidates a plan scores unasked"
            if over_plan
            else f"more than the {duration(bound_seconds)} a command runs unasked"
        )
        raise ValueError(f"{describe(cost)}: {beyond}; give {ACCEPT_FLAG} to run it anyway")
    if (cost.seconds or 0.0) > ANNOUNCE_SECONDS or cost.candidates > ANNOUNCE_CANDIDATES:
        return describe(cost)
    return None


def announce(line: str | None) -> None:
    """Print :func:`check_cost`'s line, if any, before the work starts."""
    if line:
        print(line, flush=True)


def run_cost(scenario) -> Cost:
    """The cost of ``pile-drake run`` of ``scenario``."""
    what = f"run: {plural(scenario.pushes, 'push')} of {scenario.model}"
    if scenario.planner.horizon > 1:
        what += f" planning {scenario.planner.horizon} pushes ahead, beam {scenario.planner.beam}"
    return Cost(what, 1, scenario.pushes, decision_candidates(scenario), run_seconds(scenario), 1)


def sweep_cost(scenarios_by_model: dict, targets: int, seeds: int, workers: int | None) -> Cost:
    """The cost of a sweep: for each model, one of its scenarios (they differ from each
    other's only by target and seed), run on ``targets x seeds`` piles."""
    models = len(scenarios_by_model)
    runs = models * targets * seeds
    first = next(iter(scenarios_by_model.values()))
    cpu = [run_seconds(s) for s in scenarios_by_model.values()]
    seconds = None if None in cpu else sum(cpu) * targets * seeds / (workers or 1)
    pushes = plural(first.pushes, "push")
    what = (
        f"sweep: {plural(models, 'model')} x {plural(targets, 'target')} x {plural(seeds, 'seed')} "
        f"= {plural(runs, 'run')} of {pushes} ({plural(runs * first.pushes, 'push')})"
    )
    candidates = max(decision_candidates(s) for s in scenarios_by_model.values())
    return Cost(what, runs, first.pushes, candidates, seconds, workers)
