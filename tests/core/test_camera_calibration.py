"""Cameras from other tools' calibration TOML (``camera --calibration``), against a known camera."""

import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cyclic_motion.cli import main
from cyclic_motion.core.camera import camera_from_view
from cyclic_motion.core.camera_calibration import read_calibration_toml
from cyclic_motion.core.errors import CyclicMotionError

REAL = os.path.join(os.path.dirname(__file__), "..", "..", "sample_scenes", "real")


def _toml(path, cam, name="cam_1", distortions=(0.0, 0.0, 0.0, 0.0), size=None, drop=None):
    rvec = Rotation.from_matrix(cam.R).as_rotvec()
    keys = {"name": f'"{name}"', "size": list(size or cam.resolution), "matrix": cam.K.tolist(),
            "distortions": list(distortions), "rotation": rvec.tolist(), "translation": cam.t.tolist(),
            "fisheye": "false"}
    keys.pop(drop, None)
    with open(path, "w") as fh:
        fh.write(f"[{name}]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items()))
    return path


def test_a_written_camera_reads_back_and_projects_the_same(tmp_path):
    cam = camera_from_view((1280, 720), 1.4, fov=55.0, tilt=6.0, roll=2.0)
    got = read_calibration_toml(_toml(tmp_path / "c.toml", cam))
    np.testing.assert_allclose(got.K, cam.K, atol=1e-9)
    np.testing.assert_allclose(got.R, cam.R, atol=1e-9)
    np.testing.assert_allclose(got.t, cam.t, atol=1e-9)
    points = np.array([[0.5, 6.0, 0.0], [-1.0, 9.0, 1.7]])
    np.testing.assert_allclose(got.project(points)[0], cam.project(points)[0], atol=1e-6)


def test_a_downscaled_video_keeps_the_camera_on_the_pixel_grid(tmp_path):
    cam = camera_from_view((1280, 720), 1.4, fov=55.0, tilt=6.0)
    half = read_calibration_toml(_toml(tmp_path / "c.toml", cam), resolution=(640, 360))
    points = np.array([[0.5, 6.0, 0.0], [-1.0, 9.0, 1.7], [2.0, 12.0, 0.3]])
    full_px = cam.project(points)[0]
    # Pixel centres: a continuous coordinate c at full size is (c + 0.5) / 2 - 0.5 at half size.
    np.testing.assert_allclose(half.project(points)[0], (full_px + 0.5) / 2 - 0.5, atol=1e-6)
    assert half.resolution == (640, 360)


def test_bad_calibrations_are_refused_naming_the_problem(tmp_path):
    cam = camera_from_view((1280, 720), 1.4, fov=55.0, tilt=6.0)
    cases = ((_toml(tmp_path / "d.toml", cam, distortions=(0.1, 0.0, 0.0, 0.0)), {}, "distortion"),
             (_toml(tmp_path / "m.toml", cam, drop="translation"), {}, "'translation'"),
             (_toml(tmp_path / "a.toml", cam), {"resolution": (640, 480)}, "aspect ratio"),
             (_toml(tmp_path / "n.toml", cam), {"camera": "other"}, "no camera 'other'"))
    for path, kw, text in cases:
        with pytest.raises(CyclicMotionError, match=text):
            read_calibration_toml(path, **kw)


def test_the_shipped_real_clip_gets_a_level_camera_1_71_m_above_its_ground(tmp_path, capsys):
    out = tmp_path / "camera.npz"
    argv = ["camera", "--calibration", os.path.join(REAL, "calibration.toml"), "--video",
            os.path.join(REAL, "walk_side.mp4"), "--out", str(out)]
    assert main(argv) == 0
    with np.load(out) as z:
        assert tuple(z["resolution"]) == (884, 496) and float(z["fps"]) == 30.0 and float(z["floor"]) == 0.0
        R, t, K = z["R"], z["t"], z["K"]
    centre = -R.T @ t
    assert centre[2] == pytest.approx(1.71, abs=0.01)
    assert abs(R[2, 2]) < 0.01                      # the optical axis is horizontal: a level camera
    assert K[0, 0] == pytest.approx(2520.09 / 2, rel=1e-3) and K[1, 1] == K[0, 0]   # 497 rows cropped to 496
    # Giving a view as well is refused: the calibration is the whole camera.
    assert main(argv[:-2] + ["--fov", "50", "--out", str(tmp_path / "bad.npz")]) == 2
    assert "--calibration gives the whole camera" in capsys.readouterr().err
    assert not (tmp_path / "bad.npz").exists()
