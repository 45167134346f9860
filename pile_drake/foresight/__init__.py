"""Foresight models f(I, u): one batched interface for all of them (see base.py)."""

from .base import ForesightModel, IdentityModel
from .object_centric import ObjectCentricModel
from .oracle import OracleModel
from .registry import MODEL_NAMES, ORACLE_PROPOSALS, make_model

__all__ = [
    "ForesightModel",
    "IdentityModel",
    "ObjectCentricModel",
    "OracleModel",
    "MODEL_NAMES",
    "ORACLE_PROPOSALS",
    "make_model",
]
