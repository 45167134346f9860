"""A few phone photos of a real cutting board with diced carrots, as PNG files.

    python examples/phone_photo.py FOLDER [--size 1280x960]

Writes pale- and dark-wood photos (the sheet under the board, markers glued on a bigger
board, a turned sheet with a hand over one marker, a dim and shaky shot) into FOLDER,
each with the time it took. The photos' truth (camera, markers, carrots) is in the
PhonePhoto the renderer returns; here only the images are kept.
"""

import argparse
import time
from pathlib import Path

import cv2

from pile_drake.vision.phone_photo import render_phone_photo
from pile_drake.vision.phone_photo_scene import Light, MarkerSetup, PhoneCamera, PhoneScene


def scenes(camera: PhoneCamera) -> dict[str, PhoneScene]:
    return {
        "pale": PhoneScene(camera=camera),
        "dark": PhoneScene(wood="dark", table="terrazzo", seed=1, camera=camera),
        "dark_on_board": PhoneScene(
            wood="dark",
            seed=2,
            markers=MarkerSetup(placement="on_board"),
            light=Light(white_balance="warm", exposure=1.3),
            camera=camera,
        ),
        "pale_turned_hand": PhoneScene(
            seed=3,
            markers=MarkerSetup(sheet_turn_deg=90, hidden_markers=[0]),
            light=Light(key_azimuth_deg=30.0, white_balance="cold"),
            camera=camera,
        ),
        "pale_dim_shaky": PhoneScene(
            seed=4,
            board_thickness=0.015,
            light=Light(dim=True, exposure=0.8),
            camera=PhoneCamera(
                image_size=camera.image_size, moved_deg=(3.0, -2.0), motion_blur_px=4.0, motion_blur_deg=20.0
            ),
        ),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--size", default="1280x960", help="WIDTHxHEIGHT, e.g. 4032x3024")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    args.folder.mkdir(parents=True, exist_ok=True)
    for name, scene in scenes(PhoneCamera(image_size=(width, height))).items():
        start = time.perf_counter()
        photo = render_phone_photo(scene)
        path = args.folder / f"{name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(photo.rgb, cv2.COLOR_RGB2BGR))
        print(f"{path}  {time.perf_counter() - start:.2f} s")


if __name__ == "__main__":
    main()
