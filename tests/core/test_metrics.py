"""Metrics against hand-computed values."""

import numpy as np
import pytest

from cyclic_motion.core import metrics
from cyclic_motion.core.errors import CyclicMotionError


def test_mpjpe_absolute_and_root_relative():
    true = np.zeros((2, 15, 3))
    pred = true.copy()
    pred[..., 0] += 0.1                       # everything 10 cm off along x
    assert metrics.mpjpe(pred, true) == pytest.approx(100.0)
    assert metrics.mpjpe_root_relative(pred, true) == pytest.approx(0.0)
    pred[:, 3, 1] += 0.15                     # one joint a further 15 cm off
    assert metrics.mpjpe_root_relative(pred, true) == pytest.approx(150.0 / 15)
    np.testing.assert_allclose(metrics.per_frame_error(pred, true), metrics.mpjpe(pred, true))


def test_angle_error_wraps():
    a = np.array([[np.pi - 0.01, 0.0]])
    b = np.array([[-np.pi + 0.01, np.radians(10)]])
    assert metrics.angle_error(a, b) == pytest.approx((np.degrees(0.02) + 10) / 2)


def test_phase_error_is_circular():
    assert metrics.phase_error(np.array([0.95, 0.5]), np.array([0.05, 0.25])) == pytest.approx(0.175)


def test_reprojection_error_in_pixels():
    K = np.array([[100.0, 0, 50], [0, 100.0, 50], [0, 0, 1]])
    R, t = np.eye(3), np.array([0.0, 0.0, 5.0])
    true = np.zeros((1, 2, 3))
    pred = true + np.array([0.05, 0.0, 0.0])  # 5 cm sideways at 5 m: 1 px
    assert metrics.reprojection_error(pred, true, K, R, t) == pytest.approx(1.0)


def test_shape_mismatch_is_a_domain_error():
    with pytest.raises(CyclicMotionError):
        metrics.mpjpe(np.zeros((2, 15, 3)), np.zeros((3, 15, 3)))
