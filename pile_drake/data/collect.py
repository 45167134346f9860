"""Data collection: (image before, action, image after, pile seed) from the loop's own
simulator and camera, written chunk by chunk into a zarr store.

Two kinds:

- ``push-frame``: training pairs for the switched-linear model, sample ``i`` in push-length
  bin ``i % bins`` (so each bin gets ``samples / bins`` pairs, 1,000 each in the paper).
  Headings are uniform; with probability ``contact_fraction`` the push is aimed through a
  random piece (the pair then shows the pile being pushed, which is what a model must
  learn), otherwise its start is uniform over the action grid's extent.
- ``random``: actions drawn uniformly from the controller's action grid (test sets, and
  DVF-Original's training triples).

Every sample draws a fresh pile from its own seed: between ``carrots_min`` and
``carrots_max`` pieces, spawned in a random square region of the board (half size from
just large enough to hold them to the whole board) and settled, so the data spans sparse
scatters and dense heaps like those the closed loop produces. Sample ``i`` depends only on
``(seed, i)``: any worker count, and any interruption and resumption, gives the same data.
"""

import dataclasses
import gc
from dataclasses import dataclass, field

import numpy as np

from ..pile.actions import ActionGridSpec
from ..pile.params import PLANTS, PileParams
from ..pile.push_cycle import PushCycle, simulate_cycle
from ..pile.pymunk_engine import PilePhysics
from ..pile.shapes import CarrotShapes
from ..util.config import SEED, Range, Validated
from ..vision.raster import PileRasterizer

KINDS = ("push-frame", "random")


@dataclass
class CollectConfig(Validated):
    """Everything that determines a dataset; stored in the zarr store's attributes."""

    kind: str = "push-frame"
    samples: int = 5000
    seed: int = 0
    resolution: int = 32
    chunk: int = 50
    carrots_min: int = 30
    carrots_max: int = 200
    contact_fraction: float = 0.8
    plant: str = "pymunk"
    #: the engine's own settings, recorded with the data so that a store collected with
    #: other ones is not resumed (the multibody pile's MultibodyPileConfig as a mapping;
    #: empty for pymunk, whose settings are ``pile``)
    engine: dict = field(default_factory=dict)
    pile: PileParams = field(default_factory=PileParams)
    push_cycle: PushCycle = field(default_factory=PushCycle)
    action_grid: ActionGridSpec = field(default_factory=ActionGridSpec)

    RANGES = {
        "samples": Range(1, 10_000_000),
        "seed": SEED,
        "resolution": Range(4, 1024),
        "chunk": Range(1, 100_000),
        "carrots_min": Range(1, 2000),
        "carrots_max": Range(1, 2000),
        "contact_fraction": Range(0.0, 1.0),
    }

    def validate(self) -> None:
        super().validate()
        if self.kind not in KINDS:
            raise ValueError(f"collection kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.plant not in PLANTS:
            raise ValueError(f"collection plant must be one of {', '.join(PLANTS)}, got {self.plant!r}")
        if self.carrots_min > self.carrots_max:
            raise ValueError(f"need carrots_min <= carrots_max, got {self.carrots_min}, {self.carrots_max}")
        self.pile.validate()
        self.push_cycle.validate()
        self.action_grid.validate()

    def to_dict(self) -> dict:
        """The fields as plain data; no ``engine`` key when it is empty (pymunk), so stores
        collected before it existed still resume."""
        data = super().to_dict()
        if not data["engine"]:
            del data["engine"]
        return data

    @property
    def chunks(self) -> int:
        return -(-self.samples // self.chunk)


def sample_pile_seed(seed: int, i: int) -> int:
    """The seed of sample ``i``'s pile: a function of (collection seed, i) only."""
    return int(np.random.SeedSequence([int(seed), int(i)]).generate_state(1, np.uint32)[0])


def random_pile(config: CollectConfig, pile_seed: int, physics_class=None):
    """(physics, settled state, rng) of one sample's pile. ``physics_class`` (called
    with the pile's parameters and shapes) is the engine ``config.plant`` names:
    :class:`PilePhysics` by default, or the multibody pile's class, which the caller
    above this layer passes in."""
    rng = np.random.default_rng(pile_seed)
    count = int(rng.integers(config.carrots_min, config.carrots_max + 1))
    params = dataclasses.replace(config.pile, count=count)
    physics = (physics_class or PilePhysics)(params, CarrotShapes.random(params, rng))
    lim = params.board.half - params.spawn_margin
    # Region just large enough to hold the pieces at ~60% packing, up to the whole board.
    needed = 0.5 * np.sqrt(physics.shapes.areas.sum() / 0.6)
    half = rng.uniform(min(max(needed, 0.05), lim), lim)
    center = rng.uniform(-(lim - half), lim - half, 2) if half < lim else np.zeros(2)
    state = physics.settle(physics.spawn(rng, center, half))
    return physics, state, rng


def sample_action(config: CollectConfig, i: int, physics: PilePhysics, state, rng) -> tuple[np.ndarray, int]:
    """Sample ``i``'s action and its push-length bin."""
    board = physics.params.board
    lengths = np.asarray(config.action_grid.lengths, dtype=float)
    if config.kind == "random":
        grid = config.action_grid.build(board)
        action = grid[rng.integers(len(grid))]
        return action, int(config.action_grid.length_bin(action[3]))
    b = i % len(lengths)
    theta = rng.uniform(0.0, 2.0 * np.pi)
    d = np.array([np.cos(theta), np.sin(theta)])
    n = np.array([-d[1], d[0]])
    extent = config.action_grid.extent
    if rng.random() < config.contact_fraction:
        piece = physics.layout.carrot_poses(state)[rng.integers(physics.params.count), :2]
        s = rng.uniform(0.0, lengths[b])
        t = rng.uniform(-0.5, 0.5) * physics.params.bar_width
        start = piece - s * d - t * n
    else:
        start = rng.uniform(-extent, extent, 2)
    start = np.clip(start, -extent, extent)
    return np.array([start[0], start[1], theta, lengths[b]]), b


def make_sample(config: CollectConfig, i: int, physics_class=None) -> dict:
    """One (before, action, after) pair, deterministic in (config, i)."""
    pile_seed = sample_pile_seed(config.seed, i)
    physics, state, rng = random_pile(config, pile_seed, physics_class)
    action, b = sample_action(config, i, physics, state, rng)
    after = simulate_cycle(physics, state, action, config.push_cycle)
    raster = PileRasterizer(physics.shapes, physics.params.board, config.resolution)
    return {
        "before": raster.render(physics.layout.carrot_poses(state)),
        "after": raster.render(physics.layout.carrot_poses(after)),
        "action": action,
        "bin": b,
        "pile_seed": pile_seed,
        "carrots": physics.params.count,
    }


def make_chunk(job) -> dict:
    """Samples ``[lo, hi)`` of a collection, stacked: the unit of work and of writing."""
    config_dict, lo, hi, physics_class = job
    config = CollectConfig.from_dict(config_dict)
    samples = []
    for i in range(lo, hi):
        samples.append(make_sample(config, i, physics_class))
        if physics_class is not None:
            # A Drake pile's plant, SceneGraph and diagram hold each other in a reference
            # cycle that only the garbage collector frees, and their C++ memory (130 MB at
            # 60 pieces) never prompts it to run: 300 samples grew a worker past 13 GB.
            gc.collect()
    return {key: np.stack([s[key] for s in samples]) for key in samples[0]}
