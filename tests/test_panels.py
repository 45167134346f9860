import cv2
import numpy as np

from pile_drake.visualization import panels


def test_png_texture_keeps_pixels_and_orientation():
    colors = np.ones((4, 4, 3))
    colors[0, 3] = [1.0, 0.0, 0.0]  # top-right cell red
    img = cv2.imdecode(np.frombuffer(panels.png_bytes(colors, upscale=8), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (32, 32, 3)
    assert tuple(img[2, 30]) == (0, 0, 255) and tuple(img[30, 2]) == (255, 255, 255)  # BGR


def test_text_and_quads():
    mask = panels.text_mask("V = 0.01")
    assert mask.any() and mask.shape[1] > mask.shape[0]
    png, aspect = panels.text_png("push 3")
    assert png[:4] == b"\x89PNG" and aspect > 1
    obj, mtl = panels.textured_quad_obj(0.2, 0.1)
    assert obj.count("\nv ") == 4 and "map_Kd panel.png" in mtl
    line = panels.rectangle_outline(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]), 0.1)
    assert line.shape == (3, 5) and np.allclose(line[:, 0], line[:, -1])
