"""Phone photos shared by the perception tests, each with its empty-board twin taken
before any move: rendered once per test session (pile_drake.vision.phone_photo, about a
second each) and kept in the session's folder, so that the test processes share them."""

import dataclasses
import os
import pickle
from functools import cache
from pathlib import Path

from pile_drake.vision.phone_photo import render_phone_photo
from pile_drake.vision.phone_photo_scene import CarrotPile, Light, MarkerSetup, PhoneCamera, PhoneScene

#: small enough to render in about a second, large enough for markers to be found
SIZE = (1024, 768)

SCENES = {
    "pale": dict(),
    "dark": dict(wood="dark"),
    "dark bright": dict(wood="dark", light=Light(exposure=1.5)),
    "moved": dict(camera={"moved_deg": (3.0, 1.5)}),
    "moved hidden": dict(camera={"moved_deg": (3.0, 1.5)}, markers=MarkerSetup(hidden_markers=[0, 1, 2])),
    "two hidden": dict(markers=MarkerSetup(hidden_markers=[0, 1])),
    "turned marker": dict(markers=MarkerSetup(turned_markers={2: 90})),
    "sheet 90": dict(markers=MarkerSetup(sheet_turn_deg=90)),
    "sheet 180": dict(markers=MarkerSetup(sheet_turn_deg=180)),
    "on board": dict(markers=MarkerSetup(placement="on_board")),
}


def scene(name: str, seed: int = 3) -> PhoneScene:
    changes = dict(SCENES[name])
    camera = PhoneCamera(image_size=SIZE, **changes.pop("camera", {}))
    return PhoneScene(seed=seed, camera=camera, **changes)


def _kept(key: str, make):
    """``make()``, kept in ``$PILE_DRAKE_TEST_PHOTOS`` (set by conftest.py) for the other
    test processes of the session: a pickle this session wrote itself."""
    folder = os.environ.get("PILE_DRAKE_TEST_PHOTOS")
    path = Path(folder) / f"{key}.pickle" if folder else None
    if path is not None and path.is_file():
        with open(path, "rb") as f:
            return pickle.load(f)
    value = make()
    if path is not None:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            pickle.dump(value, f)
        os.replace(tmp, path)
    return value


@cache
def photo(name: str, seed: int = 3):
    """The photo of the named scene, with carrots."""
    return _kept(f"photo-{name}-{seed}", lambda: render_phone_photo(scene(name, seed)))


@cache
def empty(name: str, seed: int = 3):
    """Its empty board, the camera where it was before it moved, no hand over the markers."""
    s = scene(name, seed)
    board = dataclasses.replace(
        s,
        carrots=CarrotPile(n_carrots=0),
        camera=dataclasses.replace(s.camera, moved_deg=(0.0, 0.0)),
        markers=dataclasses.replace(s.markers, hidden_markers=()),
    )
    return _kept(f"empty-{name}-{seed}", lambda: render_phone_photo(board))


def board_error_mm(calibration, truth, z: float = 0.0):
    """(mean, max) mm between 11 x 11 points of the plane ``z`` and where ``calibration``
    reads them at the pixels where the true camera of ``truth`` sees them."""
    import numpy as np

    g = np.linspace(-0.25, 0.25, 11)
    xy = np.array([[x, y] for x in g for y in g])
    seen = calibration.to_board(truth.project(np.column_stack([xy, np.full(len(xy), z)])), z)
    e = 1000.0 * np.linalg.norm(seen - xy, axis=1)
    return float(e.mean()), float(e.max())
