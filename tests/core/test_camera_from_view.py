"""A camera from field of view, height and tilt (the ``camera`` command), against the geometry it states."""

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.camera import camera_from_view


def test_floor_points_and_image_edges_project_where_the_trigonometry_puts_them():
    w, h, fov, height, tilt = 640, 480, 62.0, 1.2, 8.0
    cam = camera_from_view((w, h), height, fov=fov, tilt=tilt)
    assert np.allclose(cam.R @ cam.R.T, np.eye(3)) and np.linalg.det(cam.R) > 0
    np.testing.assert_allclose(cam.centre, [0.0, 0.0, height], atol=1e-12)
    f, cy = cam.K[1, 1], (h - 1) / 2
    for d in (2.0, 5.0, 14.5):   # a floor point straight ahead, d metres away
        u, v = cam.project(np.array([[0.0, d, 0.0]]))[0][0]
        assert u == pytest.approx((w - 1) / 2)
        assert v == pytest.approx(cy + f * np.tan(np.arctan2(height, d) - np.radians(tilt)), abs=1e-9)
    # The horizontal field of view spans the image: a point at fov / 2 on the camera's level lands on its edge.
    level = camera_from_view((w, h), height, fov=fov, tilt=0.0)
    edge = np.array([[np.tan(np.radians(fov / 2)) * 10.0, 10.0, height]])
    assert level.project(edge)[0][0, 0] == pytest.approx(w - 0.5)


def test_the_horizon_row_sets_the_tilt():
    cam = camera_from_view((1280, 720), 1.5, focal_px=900.0, horizon_row=250.0)
    far = np.array([[0.0, 1e7, 1.5]])   # a point at the camera's height, very far ahead: on the horizon
    assert cam.project(far)[0][0, 1] == pytest.approx(250.0, abs=1e-3)
    assert cam.K[0, 0] == 900.0


def test_the_command_writes_the_camera_part_and_refuses_bad_values(tmp_path, capsys):
    out = tmp_path / "camera.npz"
    assert main(["camera", "--resolution", "640x480", "--fov", "62", "--height", "1.2", "--tilt", "5",
                 "--fps", "30", "--out", str(out)]) == 0
    with np.load(out) as z:
        assert {"K", "R", "t", "resolution", "floor", "fps"} <= set(z.files) and float(z["floor"]) == 0.0
        assert tuple(z["resolution"]) == (640, 480)
    for bad, text in ((["--fov", "190"], "field of view"), (["--fov", "60", "--height", "-1"], "height"),
                      (["--fov", "60", "--tilt", "95"], "tilt")):
        argv = ["camera", "--resolution", "640x480", "--height", "1.2", "--tilt", "5", *bad, "--out",
                str(tmp_path / "bad.npz")]
        assert main(argv) == 2
        assert text in capsys.readouterr().err and not (tmp_path / "bad.npz").exists()
