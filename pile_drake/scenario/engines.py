"""The pile physics a data collection steps, by the engine's name."""

import functools

from ..multibody.config import MultibodyPileConfig
from ..pile.params import PLANTS
from ..pile.pymunk_engine import PilePhysics
from .closed_loop import config_fields
from .variants import MultibodyPile


def pile_physics_class(plant: str, multibody: MultibodyPileConfig | None = None):
    """The physics class of ``plant`` (one of :data:`PLANTS`), called with the pile's
    parameters and shapes: what a collection of that plant's pairs steps (the multibody
    pile with ``multibody``'s settings, default the defaults)."""
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    if plant == "multibody":
        from ..multibody.physics import MultibodyPilePhysics

        return functools.partial(MultibodyPilePhysics, config=multibody or MultibodyPileConfig())
    return PilePhysics


def collection_engine(config, multibody: MultibodyPileConfig | None = None):
    """Record ``config.plant``'s engine settings in the :class:`CollectConfig` ``config``
    (``multibody``, default the defaults, for the multibody pile) and return the physics
    class that steps it, for :func:`~pile_drake.data.dataset.collect`."""
    if config.plant == "multibody":
        multibody = multibody or MultibodyPileConfig()
        if isinstance(multibody, MultibodyPile):  # a scenario's: the engine record keeps its plain form
            multibody = MultibodyPileConfig.from_dict(config_fields(multibody, MultibodyPileConfig))
        multibody.validate()
        config.engine = multibody.to_dict()
    return pile_physics_class(config.plant, multibody)
