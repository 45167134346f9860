"""What a closed loop costs, estimated before it runs: the candidate pushes its planner
scores per decision and its seconds, from per-unit costs measured once on the project's
machine (below). ``pile-drake run`` and ``sweep`` announce and bound their work with them
(cli/costs.py); the report's cost model (report/plan.py) falls back on them for a run of
which no kept run says better."""

from __future__ import annotations

# Measured (December 2026) on the project's machine (2 x86 cores, AVX2, no BF16), one
# process, with benchmarks/unit_costs.py: the default scenario, the pymunk pile of 100
# carrots, the 32 x 32 raster camera, the 3,240-push grid, greedy. Seconds per push of the
# whole loop (decision, simulation, camera): a run of 8 pushes (the DVF models: 3) less a
# run of none. A model's pushes move more or less of the pile, so the simulation's share
# is the model's own: the identity model's pushes hardly touch it. (The object-centric
# model's: from the quick report's target loops, 20 s for 12 runs of 25 pushes; its first
# 8 pushes in the benchmark hardly touched the pile.)
PUSH_SECONDS = {
    "identity": 0.005,
    "linear": 0.054,
    "object-centric": 0.06,
    "dvf-affine": 7.6,
    "dvf-original": 4.25,  # its skip features convolved once a decision (4.5 s before)
}
# Of which the decision (the compute study's greedy step over the grid); the rest is the
# simulation, which grows with the pieces (0.020 s at 30 pieces, 0.176 s at 300 for linear)
DECISION_SECONDS = {
    "identity": 0.0,
    "linear": 0.0014,
    "object-centric": 0.03,
    "dvf-affine": 7.5,
    "dvf-original": 4.2,
}
# A DVF decision is its networks' convolutions: measured above on both cores (2 threads);
# a worker of a pool as large as the machine has one core (one thread, the other core
# busy with the other worker's), and takes this many times as long (DVF-Original 6.9-7.9 s
# against 4.2 s, DVF-Affine 12.7-13.9 s against 7.6 s: two such workers side by side)
DVF_ONE_THREAD_FACTOR = 1.75
# The oracle simulates its ``oracle_max_simulated`` candidates on pymunk: seconds per
# candidate at 100 pieces (2.36 s a push at 48, 1.16 s at 24; 6.6 s at 300 pieces)
ORACLE_CANDIDATE_SECONDS = 0.049
# Seconds to score one candidate push on one image (the model's lyapunov_values over the
# whole grid, divided by 3,240; 5 repeats, DVF 1): what each further depth of a beam
# search pays per kept image and grid push. The compiled switched-linear scorer makes it a
# product; a DVF model runs its network once per candidate.
CANDIDATE_SECONDS = {
    "identity": 1e-8,
    "linear": 0.43e-6,
    "object-centric": 18e-6,
    "dvf-affine": 7.8e-3,
    "dvf-original": 6.1e-3,
}
# What a beam search adds per candidate beyond scoring it: the predicted images, the sort
# of every kept image's scores. plan_action with linear took 1.98 us a candidate at
# horizon 3, beam 100 (651,240 candidates, 1.29 s) and 1.83 us at horizon 4, beam 300
# (2.9 million, 5.3 s), against the 0.43 us of the scorer alone.
PLAN_SECONDS_PER_CANDIDATE = 1.5e-6
# Drake's multibody pile steps the pile far more finely: its push costs this many times
# the pymunk one of the same model (2.68 s a push against 0.054 s, linear, 100 pieces);
# the rendered camera draws and thresholds a colour image through the Drake diagram
# (+0.007 s); the arm's diagram steps the iiwa at 2 ms through the push cycle (+1.05 s)
MULTIBODY_FACTOR = 50.0
RENDERED_SECONDS = 0.007
ARM_PUSH_SECONDS = 1.05
# A run's start (a run of no push): the pile dropped and settled and the model made, the
# Drake diagram built for a rendered camera or the arm, the multibody pile's plant
START_SECONDS = {"core": 0.15, "diagram": 0.7, "multibody": 6.7}


def push_seconds(
    model: str,
    candidates: int,
    actions: int,
    plant: str = "pymunk",
    camera: str = "raster",
    pieces: int = 100,
    arm: bool = False,
    oracle_simulated: int = 48,
    threads: int = 2,
) -> float:
    """Estimated seconds (s) of one push of ``model``: its decision, the simulation of its
    push scaled to ``pieces`` (on ``plant``: the multibody pile's is slower), the rendered
    camera's and the arm's seconds, and the scoring of the ``candidates - actions`` pushes
    a deeper plan adds. The oracle's decision is the simulation of ``oracle_simulated``
    candidates; a DVF decision on one thread (``threads``) is slower."""
    extra = max(0, candidates - actions) * (CANDIDATE_SECONDS.get(model, 0.0) + PLAN_SECONDS_PER_CANDIDATE)
    if model == "oracle":
        decision, simulation = ORACLE_CANDIDATE_SECONDS * oracle_simulated * pieces / 100, PUSH_SECONDS["linear"]
    else:
        decision, simulation = DECISION_SECONDS[model], PUSH_SECONDS[model] - DECISION_SECONDS[model]
        if model.startswith("dvf") and threads < 2:
            decision *= DVF_ONE_THREAD_FACTOR
    simulation *= pieces / 100 * (MULTIBODY_FACTOR if plant == "multibody" else 1.0)
    seconds = decision + simulation + (RENDERED_SECONDS if camera == "rendered" else 0.0)
    return seconds + (ARM_PUSH_SECONDS if arm else 0.0) + extra


def duration(seconds: float) -> str:
    """``seconds`` (s) as a person reads it: 40 s, 12 min, 3.5 h, 9 days."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / 86400:.0f} days"


def grid_size(scenario) -> int:
    """The pushes of ``scenario``'s action grid."""
    g = scenario.action_grid
    return g.positions**2 * g.headings * len(g.lengths)


def decision_candidates(scenario) -> int:
    """The candidate pushes ``scenario``'s planner scores per decision (the planner's count)."""
    from ..control.planning import candidates_per_decision

    return candidates_per_decision(scenario.planner.horizon, scenario.planner.beam, grid_size(scenario))


def run_seconds(scenario) -> float:
    """Estimated seconds (s) of one run of ``scenario`` (a
    :class:`~pile_drake.scenario.ClosedLoopScenario`): its start and its pushes."""
    return flat_run_seconds(scenario.to_dict())


def flat_run_seconds(scenario: dict, per_push: float | None = None, threads: int = 2) -> float:
    """:func:`run_seconds` of a scenario in its flat form (a worker's job: the report's
    cost model prices hundreds without building them); ``per_push`` (s), when known,
    instead of :func:`push_seconds`; ``threads``, the threads its worker computes on."""
    from ..control.planning import candidates_per_decision

    diagram = bool(scenario["arm"]) or scenario["camera"] != "raster"
    if per_push is None:
        g = scenario["action_grid"]
        actions = g["positions"] ** 2 * g["headings"] * len(g["lengths"])
        candidates = candidates_per_decision(int(scenario["horizon"]), int(scenario["beam"]), actions)
        per_push = push_seconds(
            scenario["model"],
            candidates,
            actions,
            scenario["plant"],
            scenario["camera"],
            int(scenario["pile"]["count"]),
            bool(scenario["arm"]),
            int(scenario.get("oracle_max_simulated", 48)),
            threads,
        )
    start = START_SECONDS["multibody" if scenario["plant"] == "multibody" else "diagram" if diagram else "core"]
    return start + int(scenario["pushes"]) * per_push
