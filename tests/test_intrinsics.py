"""Camera intrinsics (pile_drake.vision.intrinsics): the files they are read from and
written to, the same camera at another resolution, and distortion removed and put back."""

import json

import cv2
import numpy as np
import pytest

from pile_drake.vision.intrinsics import CameraIntrinsics, load_intrinsics

K = np.array([[812.5, 0.0, 646.25], [0.0, 809.0, 357.75], [0.0, 0.0, 1.0]])
D5 = np.array([-0.21, 0.083, 0.0012, -0.0007, -0.015])
CAMERA = CameraIntrinsics(K, D5, (1280, 720), 0.187)


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".xml", ".json"])
def test_save_and_load_round_trip_exactly(tmp_path, suffix):
    path = CAMERA.save(tmp_path / f"camera{suffix}")
    back = load_intrinsics(path)
    assert back == CAMERA
    assert back.image_size == (1280, 720) and back.rms_px == 0.187
    assert not list(tmp_path.glob("*.tmp*"))


def test_the_yaml_file_is_opencvs_own_layout(tmp_path):
    path = CAMERA.save(tmp_path / "camera.yaml")
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(storage.getNode("camera_matrix").mat(), K)
    np.testing.assert_array_equal(storage.getNode("distortion_coefficients").mat().ravel(), D5)
    assert storage.getNode("image_width").real() == 1280 and storage.getNode("image_height").real() == 720
    assert storage.getNode("avg_reprojection_error").real() == pytest.approx(0.187)
    assert "!!opencv-matrix" in path.read_text()


def test_the_json_file_holds_plain_lists(tmp_path):
    doc = json.loads(CAMERA.save(tmp_path / "camera.json").read_text())
    assert doc["camera_matrix"] == K.tolist() and doc["distortion_coefficients"] == D5.tolist()
    assert CameraIntrinsics.from_dict(doc) == CAMERA


def test_the_projects_old_camera_matrix_only_file_has_no_distortion(tmp_path):
    path = tmp_path / "K.yaml"
    path.write_text(f"camera_matrix: {K.tolist()}\n")
    camera = load_intrinsics(path)
    np.testing.assert_array_equal(camera.camera_matrix, K)
    assert not camera.has_distortion and camera.image_size is None and camera.rms_px is None
    uv = np.array([[10.0, 20.0], [1000.0, 700.0]])
    np.testing.assert_array_equal(camera.undistort_points(uv), uv)


@pytest.mark.parametrize(
    "text",
    [
        "camera_matrix: {km}\ndist_coeffs: {d}\n",
        "camera_matrix: {km}\ndistortion: {d}\n",
        '{{"camera_matrix": {km}, "distortion_coefficients": {d}}}',
    ],
    ids=["yaml dist_coeffs", "yaml distortion", "json"],
)
def test_plain_yaml_and_json_layouts(tmp_path, text):
    path = tmp_path / ("K.json" if text.startswith("{") else "K.yaml")
    path.write_text(text.format(km=K.tolist(), d=D5.tolist()))
    camera = load_intrinsics(path)
    np.testing.assert_array_equal(camera.camera_matrix, K)
    np.testing.assert_array_equal(camera.distortion, D5)


def test_ros_camera_info_yaml(tmp_path):
    path = tmp_path / "ost.yaml"
    path.write_text(
        "image_width: 1280\nimage_height: 720\ncamera_name: narrow_stereo\n"
        f"camera_matrix:\n  rows: 3\n  cols: 3\n  data: {K.ravel().tolist()}\n"
        "distortion_model: plumb_bob\n"
        f"distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: {D5.tolist()}\n"
        "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
        "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [800, 0, 640, 0, 0, 800, 360, 0, 0, 0, 1, 0]\n"
    )
    assert load_intrinsics(path) == CameraIntrinsics(K, D5, (1280, 720))


def test_for_image_scales_about_pixel_centres():
    half = CAMERA.for_image(640, 360)
    assert half.image_size == (640, 360)
    # A pixel-centre point of the full image and the same scene point in the half-size
    # one: pixel u covers [u - 0.5, u + 0.5], so u' = (u + 0.5) / 2 - 0.5.
    ray = np.array([0.21, -0.13, 1.0])
    u_full = (K @ ray)[:2]
    u_half = (half.camera_matrix @ ray)[:2]
    np.testing.assert_allclose(u_half, (u_full + 0.5) / 2 - 0.5)
    np.testing.assert_array_equal(half.distortion, CAMERA.distortion)
    assert CAMERA.for_image(1280, 720) is CAMERA
    unknown = CameraIntrinsics(K, D5, None)
    assert unknown.for_image(640, 360) is unknown
    # A phone's downscale rounds to whole pixels: 4032 x 3024 -> 1000 x 750 is 4:3 to a pixel.
    assert CameraIntrinsics(K, D5, (4032, 3024)).for_image(1000, 750).image_size == (1000, 750)
    with pytest.raises(ValueError, match="1280x720.*1280x960") as err:
        CAMERA.for_image(1280, 960)
    assert "\n" not in str(err.value)


def test_undistort_and_distort_are_inverse_to_a_thousandth_of_a_pixel():
    rng = np.random.default_rng(3)
    uv = rng.uniform([0, 0], [1280, 720], (2000, 2))
    ideal = CAMERA.undistort_points(uv)
    assert np.abs(ideal - uv).max() > 20  # the distortion is strong in the corners
    np.testing.assert_allclose(CAMERA.distort_points(ideal), uv, atol=1e-3)
    np.testing.assert_allclose(CAMERA.undistort_points(CAMERA.distort_points(uv)), uv, atol=1e-3)
    # The principal point has no distortion; the ideal pixel of a distorted one follows
    # OpenCV's model, r_d = r (1 + k1 r^2 + ...): barrel (k1 < 0) pulls points inwards.
    np.testing.assert_allclose(CAMERA.undistort_points(K[:2, 2][None]), K[:2, 2][None], atol=1e-9)
    corner = np.array([[0.0, 0.0]])
    assert np.linalg.norm(CAMERA.undistort_points(corner) - K[:2, 2]) > np.linalg.norm(corner - K[:2, 2])


def test_the_arrays_are_frozen():
    with pytest.raises(ValueError):
        CAMERA.camera_matrix[0, 0] = 1.0


@pytest.mark.parametrize(
    "text, match",
    [
        (None, "does not exist"),
        ("", "is empty"),
        ("camera_matrix: [[1, 0, 2], [0, 1\n", "is not YAML, JSON or OpenCV XML"),
        ("just words\n", "is not YAML, JSON or OpenCV XML"),
        ("focal: 3\n", "has no camera_matrix"),
        ("camera_matrix: [[800, 0, 320], [0, 800, 240]]\n", "camera_matrix must be 3 x 3"),
        ("camera_matrix: [[800, 0, 320], [0, .nan, 240], [0, 0, 1]]\n", "must be finite"),
        ("camera_matrix: [[-800, 0, 320], [0, 800, 240], [0, 0, 1]]\n", "focal lengths fx, fy must be positive"),
        ("camera_matrix: [[800, 0, 320], [0, 800, 240], [0, 0, 1]]\ndist_coeffs: [0.1, 0.2, 0]\n", "got 3"),
        ("camera_matrix: [[800, 0, 320], [0, 800, 240], [0, 0, 1]]\ndist_coeffs: [a, b, c, d]\n", "numbers only"),
        ("camera_matrix: [[800, 3, 320], [0, 800, 240], [0, 0, 1]]\n", r"\[\[fx, 0, cx\]"),
        ("camera_matrix: {rows: 3, cols: 3, data: [1, 2]}\n", "says 3 x 3 but holds 2"),
    ],
)
def test_each_bad_file_is_one_line_naming_the_flag_and_file(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises((ValueError, FileNotFoundError), match=match) as err:
        load_intrinsics(path, what="--intrinsics")
    message = str(err.value)
    assert "\n" not in message and message.startswith("--intrinsics") and "bad.yaml" in message
