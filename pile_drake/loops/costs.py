"""What a closed loop costs, estimated before it runs: the candidate pushes its planner
scores per decision and its seconds, from per-unit costs measured once on the project's
machine (below). ``pile-drake run`` and ``sweep`` announce and bound their work with them
(cli/costs.py); the report's cost model (report/plan.py) falls back on them for a run of
which no kept run says better."""

from __future__ import annotations

# Measured once (December 2026) on the project's machine (2 shared x86 cores, load average 3 to 5 while
# measuring, so on the slow side of a quiet machine), one process, the default scenario:
# the pymunk pile of 100 carrots, the 32 x 32 raster camera, the 3,240-push grid, greedy.
# Seconds per push of the whole loop (simulation, camera, decision): the mean of 10 pushes
# (the DVF models: 3 and 1). The oracle simulates its candidates, so its push is slow.
PUSH_SECONDS = {
    "identity": 0.036,
    "linear": 0.10,
    "object-centric": 0.15,
    "oracle": 3.2,
    "dvf-affine": 29.0,
    "dvf-original": 29.0,
}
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
# The other physics and camera, as a factor of a push's seconds (the linear model, 4 pushes
# each): Drake's multibody contact steps the pile far more finely; the rendered camera
# draws and thresholds a colour image through the Drake diagram.
PLANT_FACTOR = {"pymunk": 1.0, "multibody": 39.0}  # 5.4 s against 0.14 s
CAMERA_FACTOR = {"raster": 1.0, "rendered": 1.8}  # 0.25 s against 0.14 s


def push_seconds(model: str, candidates: int, actions: int, plant: str = "pymunk", camera: str = "raster") -> float:
    """Estimated seconds (s) of one push of ``model``: the measured greedy push, plus the
    scoring of the ``candidates - actions`` pushes a deeper plan adds."""
    extra = max(0, candidates - actions) * (CANDIDATE_SECONDS.get(model, 0.0) + PLAN_SECONDS_PER_CANDIDATE)
    return PUSH_SECONDS[model] * PLANT_FACTOR[plant] * CAMERA_FACTOR[camera] + extra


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


def run_seconds(scenario) -> float | None:
    """Estimated seconds (s) of one run of ``scenario``; None with the arm (not measured)."""
    if scenario.uses_arm:
        return None
    candidates = decision_candidates(scenario)
    per_push = push_seconds(scenario.model, candidates, grid_size(scenario), scenario.plant.kind, scenario.camera.kind)
    return scenario.pushes * per_push
