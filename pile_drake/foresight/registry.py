"""Build a foresight model by name, as the CLI and the diagram builder do."""

from __future__ import annotations

from .base import IdentityModel
from .oracle import OracleModel

MODEL_NAMES = ("oracle", "identity")


def make_model(name: str, *, physics, cycle, resolution: int = 32, oracle_max_simulated: int = 48, seed: int = 0):
    """A model by its CLI name; ``physics`` and ``cycle`` are the loop's own, which the
    oracle simulates."""
    if name == "oracle":
        return OracleModel(physics, cycle, resolution, max_simulated=oracle_max_simulated, seed=seed)
    if name == "identity":
        return IdentityModel(resolution)
    raise ValueError(f"unknown foresight model {name!r}; available: {', '.join(MODEL_NAMES)}")
