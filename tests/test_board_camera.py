"""The board's planes as a camera sees them (pile_drake.vision.board_camera): plane
homographies at any height, the focal length from one plane's homography, the lens."""

import numpy as np
import pytest

from pile_drake.vision.board_camera import (
    LensDistortion,
    PlaneHomographies,
    centred_camera_matrix,
    estimate_focal_length,
    focal_from_homography,
    homogeneous_apply,
    solve_board_pose,
)

W, H = 1280, 960


def look_at(tilt_deg, distance=0.9, yaw_deg=0.0):
    """X_CB of a camera on the robot's side (-y), ``tilt_deg`` from vertical, looking at
    the board's centre, image up along +y of B."""
    tilt, yaw = np.radians(tilt_deg), np.radians(yaw_deg)
    eye = distance * np.array([np.sin(yaw) * np.sin(tilt), -np.cos(yaw) * np.sin(tilt), np.cos(tilt)])
    z = -eye / np.linalg.norm(eye)  # optical axis towards the centre
    up = np.array([0.0, 1.0, 0.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R_BC = np.column_stack([x, y, z])
    X_CB = np.eye(4)
    X_CB[:3, :3] = R_BC.T
    X_CB[:3, 3] = -R_BC.T @ eye
    return X_CB


def project(K, X_CB, points):
    p = (X_CB[:3, :3] @ points.T).T + X_CB[:3, 3]
    uv = (K @ p.T).T
    return uv[:, :2] / uv[:, 2:3]


GRID = np.array([[x, y] for x in np.linspace(-0.3, 0.3, 4) for y in np.linspace(-0.3, 0.3, 4)])


def test_plane_homographies_of_a_pose_project_every_height_like_the_camera():
    K = centred_camera_matrix(900.0, W, H)
    X = look_at(40.0)
    planes = PlaneHomographies.from_pose(K, X)
    for z in (-0.03, 0.0, 0.015):
        truth = project(K, X, np.column_stack([GRID, np.full(len(GRID), z)]))
        assert np.abs(planes.project(GRID, z) - truth).max() < 1e-9
        np.testing.assert_allclose(planes.to_board(truth, z), GRID, atol=1e-12)


def test_one_measured_plane_and_the_true_focal_length_give_every_other_plane():
    K = centred_camera_matrix(900.0, W, H)
    X = look_at(40.0)
    m = -0.03  # markers on a sheet under a 3 cm board
    pts = np.column_stack([GRID, np.full(len(GRID), m)])
    H_m = homogeneous_fit(GRID, project(K, X, pts))
    planes = PlaneHomographies.from_plane(-4.2 * H_m, m, K)  # any scale and sign of the fit
    for z in (0.0, 0.015):
        truth = project(K, X, np.column_stack([GRID, np.full(len(GRID), z)]))
        assert np.abs(planes.project(GRID, z) - truth).max() < 1e-4  # the DLT fit's own precision


def homogeneous_fit(xy, uv):
    import cv2

    return cv2.findHomography(xy, uv, 0)[0]


@pytest.mark.parametrize("tilt", [25.0, 40.0, 55.0])
def test_the_focal_length_is_recovered_from_an_oblique_plane(tilt):
    K = centred_camera_matrix(1000.0, W, H)
    uv = project(K, look_at(tilt, yaw_deg=10.0), np.column_stack([GRID, np.zeros(len(GRID))]))
    f = focal_from_homography(homogeneous_fit(GRID, uv), (K[0, 2], K[1, 2]))
    assert abs(f - 1000.0) < 1e-3
    noisy = uv + np.random.default_rng(1).normal(0, 0.3, uv.shape)
    est = estimate_focal_length(GRID, noisy, (K[0, 2], K[1, 2]), 0.3)
    assert abs(est.focal_px - 1000.0) < 4 * est.std_px and est.relative_std < 0.1


def test_a_view_straight_down_does_not_determine_the_focal_length():
    K = centred_camera_matrix(1000.0, W, H)
    uv = project(K, look_at(0.0), np.column_stack([GRID, np.zeros(len(GRID))]))
    est = estimate_focal_length(
        GRID, uv + 0.2 * np.random.default_rng(2).normal(size=uv.shape), (K[0, 2], K[1, 2]), 0.2
    )
    assert not est.relative_std < 0.2  # inf or very wide: the calibration then assumes one and says so


def test_lens_distortion_round_trips_and_bends_far_points_more():
    K = centred_camera_matrix(950.0, W, H)
    lens = LensDistortion(K, np.array([-0.12, 0.03, 0.001, -0.0005, 0.0]))
    ideal = np.array([[K[0, 2], K[1, 2]], [100.0, 80.0], [1200.0, 900.0], [640.0, 20.0]])
    photo = lens.distort(ideal)
    np.testing.assert_allclose(lens.undistort(photo), ideal, atol=1e-6)
    moved = np.linalg.norm(photo - ideal, axis=1)
    assert moved[0] < 1e-6 and moved[1] > moved[3] > 1.0  # barrel: corners pulled in most
    assert LensDistortion(K, np.zeros(5)).is_identity
    with pytest.raises(ValueError, match="4, 5, 8, 12 or 14"):
        LensDistortion(K, np.zeros(3))
    with pytest.raises(ValueError, match="fx, fy > 0"):
        LensDistortion(-K, np.zeros(5))


def test_pnp_recovers_the_pose_of_coplanar_markers():
    K = centred_camera_matrix(900.0, W, H)
    X = look_at(40.0, yaw_deg=-15.0)
    pts = np.column_stack([GRID, np.full(len(GRID), -0.02)])
    pose = solve_board_pose(pts, project(K, X, pts), K)
    np.testing.assert_allclose(pose, X, atol=1e-7)


def test_homogeneous_apply_divides_through():
    Hm = np.array([[2.0, 0, 1], [0, 2.0, 0], [0, 0, 2.0]])
    np.testing.assert_allclose(homogeneous_apply(Hm, [[1.0, 1.0]]), [[1.5, 1.0]])
