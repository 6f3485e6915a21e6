"""Pinhole camera (against OpenCV's projectPoints), look-at, framing a walk, the truth file."""

import cv2
import numpy as np
import pytest

from cyclic_motion.core.camera import PinholeCamera, frame_trajectory, look_at
from cyclic_motion.core.errors import CyclicMotionError
from cyclic_motion.core.truth import TRUTH_KEYS, read_truth


def random_camera(seed):
    rng = np.random.default_rng(seed)
    R = cv2.Rodrigues(rng.normal(size=3))[0]
    K = np.array([[rng.uniform(200, 900), 0, rng.uniform(100, 300)], [0, rng.uniform(200, 900), rng.uniform(80, 200)],
                  [0, 0, 1]])
    return PinholeCamera(K, R, rng.normal(size=3), (400, 300)), rng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_projection_equals_opencv(seed):
    cam, rng = random_camera(seed)
    pts_cam = np.column_stack([rng.uniform(-2, 2, (100, 2)), rng.uniform(1, 9, 100)])
    world = (pts_cam - cam.t) @ cam.R  # R^T (X_c - t)
    uv, depth = cam.project(world)
    ref = cv2.projectPoints(world, cv2.Rodrigues(cam.R)[0], cam.t, cam.K, None)[0][:, 0]
    np.testing.assert_allclose(uv, ref, atol=1e-8)
    np.testing.assert_allclose(depth, pts_cam[:, 2], atol=1e-12)
    np.testing.assert_allclose(cam.to_camera(cam.centre), 0, atol=1e-12)
    uv2, _ = cam.project(world.reshape(10, 10, 3))  # any leading shape
    np.testing.assert_allclose(uv2.reshape(-1, 2), uv)


def test_look_at_puts_the_target_on_the_principal_point_and_up_up():
    cam = look_at(eye=(5, -3, 1.5), target=(0, 0, 1), focal_px=500, resolution=(640, 480))
    uv, depth = cam.project(np.array([[0, 0, 1], [0, 0, 2]]))
    np.testing.assert_allclose(uv[0], (319.5, 239.5), atol=1e-9)
    assert depth[0] == pytest.approx(np.linalg.norm([5, -3, 0.5]))
    assert uv[1, 1] < uv[0, 1]  # higher in the world is higher in the image (smaller v)
    np.testing.assert_allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(cam.R) == pytest.approx(1.0)
    np.testing.assert_allclose(cam.centre, (5, -3, 1.5), atol=1e-12)
    with pytest.raises(CyclicMotionError):
        look_at((0, 0, 5), (0, 0, 0), 500, (640, 480))


def test_in_frame_uses_pixel_centres_at_integers():
    cam = look_at((0, -5, 1), (0, 0, 1), 500, (640, 480))
    inside = cam.in_frame(np.array([[-0.5, -0.5], [639.5, 479.5], [-0.6, 10], [10, 479.6]]))
    assert inside.tolist() == [True, True, False, False]


def walking_box(n=60, length=4.0, heading=(1.0, 0.0)):
    """A 1.7 m tall box body (8 corners + centre line) walking ``length`` metres along ``heading``."""
    h = np.asarray(heading, float) / np.linalg.norm(heading)
    side = np.array([-h[1], h[0]])
    corners = np.array([[a * 0.25, b * 0.15, z] for a in (-1, 1) for b in (-1, 1) for z in (0.0, 1.7)])
    pts = []
    for s in np.linspace(0, length, n):
        c = np.column_stack([corners[:, 0] * h[0] + corners[:, 1] * side[0],
                             corners[:, 0] * h[1] + corners[:, 1] * side[1], corners[:, 2]])
        pts.append(c + np.array([s * h[0] + 3.0, s * h[1] - 1.0, 0.0]))
    return np.array(pts)


@pytest.mark.parametrize("heading", [(1, 0), (0.3, -1)])
def test_framing_keeps_every_frame_inside_and_the_walker_tall(heading):
    pts = walking_box(heading=heading)
    fr = frame_trajectory(pts, (640, 480))
    uv, depth = fr.camera.project(pts)
    assert fr.camera.in_frame(uv, depth, margin=0.03 * 480).all()
    heights = uv[..., 1].max(axis=1) - uv[..., 1].min(axis=1)
    assert heights.min() / 480 == pytest.approx(fr.min_height_fraction) and fr.min_height_fraction >= 0.4
    assert fr.azimuth == 90.0  # a 4 m walk fits a side view
    # Azimuth 90: the camera stands on the walker's left.
    h = np.array([*heading, 0.0]) / np.linalg.norm(heading)
    to_cam = fr.camera.centre - pts.reshape(-1, 3).mean(axis=0)
    assert np.cross(h, to_cam)[2] > 0 and abs(to_cam[:2] @ h[:2]) < 0.05 * np.linalg.norm(to_cam[:2])
    # The framing uses the frame tightly: some point comes within the margin of an edge.
    u, v = uv[..., 0], uv[..., 1]
    slack = min(u.min() + 0.5, 639.5 - u.max(), v.min() + 0.5, 479.5 - v.max())
    assert slack < 0.05 * 640


def test_framing_turns_the_camera_for_a_long_walk_and_honours_given_values():
    pts = walking_box(length=12.0)
    fr = frame_trajectory(pts, (640, 480))
    assert fr.azimuth != 90.0 and fr.min_height_fraction >= 0.4
    fixed = frame_trajectory(pts, (640, 480), azimuth=90.0, distance=9.0)
    assert fixed.azimuth == 90.0 and fixed.distance == 9.0 and fixed.min_height_fraction < 0.4
    uv, depth = fixed.camera.project(pts)
    assert fixed.camera.in_frame(uv, depth).all()
    with pytest.raises(CyclicMotionError, match="inside the walk"):
        frame_trajectory(pts, (640, 480), azimuth=0.0, distance=1.0)
    with pytest.raises(CyclicMotionError):
        frame_trajectory(np.full((3, 4, 3), np.nan), (640, 480))


def test_camera_arrays_round_trip_and_truth_reader_checks_keys(tmp_path):
    cam, _ = random_camera(4)
    back = PinholeCamera.from_arrays(cam.to_arrays())
    for k in ("K", "R", "t"):
        np.testing.assert_array_equal(getattr(back, k), getattr(cam, k))
    assert back.resolution == (400, 300)
    np.savez(tmp_path / "truth.npz", **cam.to_arrays())
    with pytest.raises(CyclicMotionError, match="keys missing"):
        read_truth(tmp_path)
    with pytest.raises(CyclicMotionError, match="not found"):
        read_truth(tmp_path / "nothing.npz")
    assert len(TRUTH_KEYS) == 12


def test_shipped_sample_footage_is_complete_and_its_joints_project_inside():
    import os

    from cyclic_motion.core.joints import JOINT_NAMES
    from cyclic_motion.core.truth import truth_sequence

    here = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "sample_scenes", "footage")
    truth = read_truth(here)
    seq = truth_sequence(truth)
    assert seq.n_frames == 60 and seq.skeleton is not None and tuple(truth["joint_names"]) == JOINT_NAMES
    video = cv2.VideoCapture(os.path.join(here, "footage.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 60
    assert (video.get(cv2.CAP_PROP_FRAME_WIDTH), video.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (320, 240)
    cam = PinholeCamera.from_arrays(truth)
    uv, depth = cam.project(truth["joints"])
    assert cam.in_frame(uv, depth).all()
