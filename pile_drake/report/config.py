"""What a report run does: the full protocol or the reduced ``--quick`` one."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class ReportConfig:
    """Sizes of every experiment of the report. ``full()`` is the paper's protocol (5,000
    push-frame pairs, 1,000 test pairs, an 800/200 least-squares split, 10 initial
    conditions per model; docs/architecture.md) where 2 cores allow it; ``quick()`` the
    same experiments, smaller, in under 30 minutes on 2 cores."""

    name: str = "full"
    push_pairs: int = 5000  # push-frame pairs collected (seed 100) to refit the linear model
    test_pairs: int = 1000  # random-action test pairs (seed 101)
    lstsq_train: int = 800
    lstsq_test: int = 200
    lstsq_resolution: int = 32  # images block-averaged to this size for the four fits (FISTA is the cost)
    seeds: int = 10  # closed-loop initial conditions per model and pile size
    pushes: int = 30
    pile_sizes: tuple = (50, 200)
    loop_models: tuple = ("oracle", "linear", "object-centric", "dvf-affine", "dvf-original", "identity")
    target_models: tuple = ("linear", "object-centric")
    target_seeds: int = 5
    target_pushes: int = 50
    targets: tuple = ("L", "ring", "letter")
    generalisation_seeds: int = 5
    ranking_states: int = 5
    ranking_actions: int = 400
    arm_models: tuple = ("linear", "object-centric")
    arm_seeds: int = 5
    arm_pushes: int = 30
    oracle_max_simulated: int = 48
    oracle_proposal: str = "auto"  # which candidates the oracle simulates (ClosedLoopScenario.oracle_proposal)
    timing_repeats: int = 3
    # the transfer study across engines (report/studies/transfer.py)
    transfer_models: tuple = ("linear", "object-centric", "dvf-affine", "dvf-original", "identity")
    transfer_seeds: int = 10
    # A multibody DVF run (30 decisions of seconds) takes ~7 min beside another: the 10
    # seeds of both DVF models are ~2.5 h on 2 cores (the loops are kept as they finish)
    transfer_dvf_seeds: int = 10
    transfer_refit_seeds: int = 5  # closed loops of the linear model fitted on multibody pairs (0: none)
    transfer_pushes: int = 30
    transfer_carrots: int = 100
    transfer_pairs: int = 300  # push-frame pairs per engine: a pymunk fit of 100 is worse than identity, of 300 better
    transfer_test_pairs: int = 40
    transfer_collect_carrots: tuple = (30, 200)  # the piles of the collected pairs, as the shipped models' data
    # planning several pushes ahead (report/studies/planning.py)
    planning_horizons: tuple = (1, 2, 3)
    planning_beam: int = 4
    planning_seeds: int = 10
    planning_oracle_seeds: int = 10  # an oracle run simulates 48 pushes a step: minutes at 300 carrots
    planning_pushes: int = 30
    planning_sizes: tuple = (100, 200, 300)
    # other models on the same piles: (model, horizons, seeds, on the sized squares only).
    # Planning with H=2 costs ~K+1 decisions a step: affordable for the object-centric
    # model (tens of ms), not for DVF (~10 s a decision on a worker: its greedy step, 3
    # seeds, on the large-pile benchmark only)
    planning_compare: tuple = (
        ("object-centric", (1, 2), 10, False),
        ("dvf-affine", (1,), 3, True),
        ("dvf-original", (1,), 3, True),
    )
    planning_fill: float = 0.6  # the sized square: the carrots cover this fraction of it
    planning_targets: tuple = ("L", "ring", "letter")
    # online adaptation (report/studies/adaptation.py)
    adaptation_seeds: int = 10
    adaptation_multibody_seeds: int = 5  # a multibody push costs seconds
    adaptation_pushes: int = 30
    adaptation_reference_pairs: int = 2000  # each pymunk pile's own pairs for its reference fit
    # --train only (see report/training.py): DVF epochs and rate-step period, and the
    # random-action triples DVF-Original trains on (the shipped one's 23,000)
    train_epochs: int = 12
    train_step: int = 5
    train_random_pairs: int = 23000
    extra: dict = field(default_factory=dict)

    @staticmethod
    def full() -> ReportConfig:
        return ReportConfig()

    @staticmethod
    def quick() -> ReportConfig:
        return ReportConfig(
            name="quick",
            push_pairs=1000,
            test_pairs=200,
            lstsq_train=150,
            lstsq_test=50,
            lstsq_resolution=16,
            seeds=3,
            pushes=15,
            loop_models=("oracle", "linear", "object-centric", "identity"),
            target_seeds=2,
            target_pushes=25,
            generalisation_seeds=2,
            ranking_states=2,
            ranking_actions=120,
            arm_models=("linear",),
            arm_seeds=1,
            arm_pushes=8,
            oracle_max_simulated=24,
            timing_repeats=1,
            train_epochs=2,
            train_step=1,
            transfer_models=("linear", "identity"),
            transfer_seeds=2,
            transfer_dvf_seeds=1,
            transfer_refit_seeds=1,
            transfer_pushes=10,
            transfer_pairs=10,
            transfer_test_pairs=5,
            planning_horizons=(1, 2),
            planning_beam=2,
            planning_seeds=2,
            planning_oracle_seeds=1,
            planning_pushes=8,
            planning_sizes=(200,),
            planning_compare=(),
            planning_targets=("L",),
            adaptation_seeds=1,
            adaptation_multibody_seeds=1,
            adaptation_pushes=8,
            adaptation_reference_pairs=100,
            train_random_pairs=1000,
        )
