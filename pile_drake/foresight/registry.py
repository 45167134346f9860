"""Build a foresight model by name, as the CLI and the diagram builder do."""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

from ..util.files import shipped_models_dir
from .base import IdentityModel
from .oracle import OracleModel

MODEL_NAMES = ("oracle", "identity", "linear", "object-centric", "dvf-original", "dvf-affine")
DVF_MODELS = ("dvf-original", "dvf-affine")  # the deep baselines, trained by foresight.dvf_training
# What ranks the oracle's candidates: a learned image model, "random" (a seeded draw), or
# "auto": the shipped linear model where it fits the board and resolution, else random.
ORACLE_PROPOSALS = ("auto", "linear", "object-centric", "dvf-original", "dvf-affine", "random")
SHIPPED = {  # linear at 32 and 64
    "linear": "linear_nnls_{resolution}",
    "object-centric": "object_centric",
    "dvf-original": "dvf_original_{resolution}",
    "dvf-affine": "dvf_affine_{resolution}",
}


def models_dir() -> Path:
    """Where the foresight models are looked up by name: ``$PILE_DRAKE_MODELS`` if set
    (a folder of files under the shipped names), else the shipped ones
    (``foresight/`` of the package data :func:`~pile_drake.util.files.shipped_models_dir`)."""
    if os.environ.get("PILE_DRAKE_MODELS"):
        return Path(os.environ["PILE_DRAKE_MODELS"])
    return shipped_models_dir() / "foresight"


@contextlib.contextmanager
def using_models(model_dir: str | None):
    """Point :func:`make_model` (here and in workers spawned meanwhile) at ``model_dir``;
    restore the previous setting afterwards. ``None``: change nothing."""
    if model_dir is None:
        yield
        return
    before = os.environ.get("PILE_DRAKE_MODELS")
    os.environ["PILE_DRAKE_MODELS"] = str(model_dir)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("PILE_DRAKE_MODELS", None)
        else:
            os.environ["PILE_DRAKE_MODELS"] = before


def shipped_model_path(name: str, resolution: int = 32) -> Path:
    suffix = {"object-centric": ".json", "dvf-original": ".safetensors", "dvf-affine": ".json"}.get(name, ".npz")
    return models_dir() / f"{SHIPPED[name].format(resolution=resolution)}{suffix}"


def model_files(name: str, path) -> list[Path]:
    """Every file the learned model ``name`` at ``path`` (as ``--model-path`` names it)
    loads, all in one folder: what a worker that does not share this disk must be sent."""
    from ..util.files import format_path, read_json, sibling_path

    if name == "linear":
        npz = format_path(path, ".npz")
        return [npz, sibling_path(npz, ".npz", ".json")]
    if name == "object-centric":
        return [format_path(path, ".json")]
    if name == "dvf-original":
        weights = format_path(path, ".safetensors")
        return [weights, sibling_path(weights, ".safetensors", ".json")]
    if name == "dvf-affine":
        index = format_path(path, ".json")
        bins = read_json(index, "DVF-Affine index").get("bins", [])
        return [index] + [index.parent / f"{b}{suffix}" for b in bins for suffix in (".safetensors", ".json")]
    return []


def models_a_run_loads(name: str, resolution: int, oracle_proposal: str = "auto") -> list[Path]:
    """The files of :func:`models_dir` that a run of model ``name`` loads by their shipped
    names: its own, or the oracle's proposal model's (``auto``: the linear model, where
    one is made for ``resolution``)."""
    if name == "oracle":
        proposal = "linear" if oracle_proposal == "auto" else oracle_proposal
        if proposal not in SHIPPED or not shipped_model_path(proposal, resolution).exists():
            return []
        name = proposal
    if name not in SHIPPED:
        return []
    return model_files(name, shipped_model_path(name, resolution))


def make_model(
    name: str,
    *,
    physics=None,
    cycle=None,
    board=None,
    resolution: int = 32,
    oracle_max_simulated: int = 48,
    oracle_proposal: str = "auto",
    seed: int = 0,
    model_path: str | None = None,
):
    """A model by its CLI name. ``physics`` and ``cycle`` are the loop's own (the oracle
    simulates them; it needs both); ``oracle_proposal`` (one of :data:`ORACLE_PROPOSALS`,
    the shipped model of that name) picks which ``oracle_max_simulated`` candidates the
    oracle simulates; ``board`` (default: the physics' board) is checked against a learned
    model's; ``model_path`` overrides the shipped file of a learned model."""
    if board is None and physics is not None:
        board = physics.params.board
    if name == "oracle":
        if physics is None or cycle is None:
            raise ValueError("the oracle model needs the loop's pile physics and push cycle")
        if oracle_proposal not in ORACLE_PROPOSALS:
            raise ValueError(f"unknown oracle proposal {oracle_proposal!r}; available: {', '.join(ORACLE_PROPOSALS)}")
        proposal = None
        if oracle_proposal == "auto":
            proposal = _auto_proposal(board, resolution)
        elif oracle_proposal != "random":
            proposal = make_model(oracle_proposal, board=board, resolution=resolution)
        return OracleModel(physics, cycle, resolution, max_simulated=oracle_max_simulated, seed=seed, proposal=proposal)
    if name == "identity":
        return IdentityModel(resolution)
    if not model_path and name in SHIPPED:
        _check_shipped(name, resolution)
    if name == "linear":
        from .switched_linear.model import SwitchedLinearModel

        path = Path(model_path) if model_path else shipped_model_path("linear", resolution)
        return SwitchedLinearModel.load(path, resolution=resolution, board=board)
    if name == "object-centric":
        from .object_centric import ObjectCentricModel

        path = Path(model_path) if model_path else shipped_model_path("object-centric")
        return ObjectCentricModel.load(path, resolution=resolution, board=board)
    if name in DVF_MODELS:
        from .dvf import load_dvf_model

        path = Path(model_path) if model_path else shipped_model_path(name, resolution)
        return load_dvf_model(name, path, resolution=resolution, board=board)
    raise ValueError(f"unknown foresight model {name!r}; available: {', '.join(MODEL_NAMES)}")


def _check_shipped(name: str, resolution: int) -> None:
    """FileNotFoundError saying what to do when no shipped ``name`` model is made for
    ``resolution`` (the shipped ones are 32 x 32, the linear one 64 x 64 too)."""
    path = shipped_model_path(name, resolution)
    if not path.exists():
        made = sorted(
            int(p.stem.rsplit("_", 1)[1])
            for p in models_dir().glob(f"{SHIPPED[name].format(resolution='*')}{path.suffix}")
            if p.stem.rsplit("_", 1)[1].isdigit()
        )
        at = ", ".join(f"{n}x{n}" for n in made) or "none"
        raise FileNotFoundError(
            f"no {name} model for {resolution}x{resolution} images in {str(models_dir())!r} (there: {at}; "
            f"expected {path.name}); "
            f"choose one of those --resolution values, or give your own with --model-path"
        )


def _auto_proposal(board, resolution: int):
    """The shipped linear model if there is one for ``resolution`` trained on ``board``;
    else None (a random subset), said once in the log: the oracle must work on any board
    and at any resolution, the shipped models exist for one board and two resolutions."""
    from .switched_linear.model import SwitchedLinearModel

    path = shipped_model_path("linear", resolution)
    if path.exists():
        model = SwitchedLinearModel.load(path, resolution=resolution)  # a corrupt shipped file still raises
        if abs(model.board.side - board.side) <= 1e-9:
            return model
    logging.getLogger(__name__).warning(
        "no shipped linear model for a %s m board at %dx%d: the oracle simulates a random subset "
        "of the touching pushes",
        board.side,
        resolution,
        resolution,
    )
    return None
