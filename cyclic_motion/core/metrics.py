"""Accuracy of a tracked motion against ground truth (docs/OVERVIEW.md, "Metrics").

Joint arrays are (F, 15, 3) in metres (the evaluation joints of
:mod:`.joints`, world coordinates); results in millimetres, degrees, pixels
or cycles.
"""

import numpy as np

from .errors import CyclicMotionError

#: Index of the pelvis in the evaluation joints (the root of root-relative errors).
PELVIS = 0


def _check(a, b):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise CyclicMotionError(f"tracked and true arrays differ in shape: {a.shape} vs {b.shape}")
    return a, b


def mpjpe(pred, true):
    """Mean per-joint position error in mm, shape (F, J, 3) inputs -> float."""
    pred, true = _check(pred, true)
    return float(np.linalg.norm(pred - true, axis=-1).mean() * 1000.0)


def mpjpe_root_relative(pred, true, root=PELVIS):
    """MPJPE in mm after subtracting each frame's root joint from both."""
    pred, true = _check(pred, true)
    return mpjpe(pred - pred[:, root:root + 1], true - true[:, root:root + 1])


def per_frame_error(pred, true):
    """Per-frame MPJPE in mm, shape (F,)."""
    pred, true = _check(pred, true)
    return np.linalg.norm(pred - true, axis=-1).mean(axis=1) * 1000.0


def angle_error(pred, true):
    """Mean absolute joint-angle difference in degrees, wrapped to [-180, 180).

    Parameters
    ----------
    pred, true : ndarray, shape (F, m)
        Radians, the same channels.
    """
    pred, true = _check(pred, true)
    d = np.mod(pred - true + np.pi, 2 * np.pi) - np.pi
    return float(np.degrees(np.nanmean(np.abs(d))))


def reprojection_error(pred, true, K, R, t):
    """Mean 2D distance in pixels between the projected joints.

    Parameters
    ----------
    pred, true : ndarray, shape (F, J, 3)
        World points.
    K, R, t : ndarray
        Pinhole camera (OpenCV convention: pixel = K (R X + t) / depth).
    """
    pred, true = _check(pred, true)

    def px(X):
        c = X @ np.asarray(R).T + np.asarray(t)
        h = c @ np.asarray(K).T
        return h[..., :2] / h[..., 2:3]

    return float(np.linalg.norm(px(pred) - px(true), axis=-1).mean())


def phase_error(pred, true):
    """Mean circular distance between phases, in cycles (0 to 0.5).

    Parameters
    ----------
    pred, true : ndarray, shape (F,)
    """
    pred, true = _check(pred, true)
    d = np.mod(pred - true + 0.5, 1.0) - 0.5
    return float(np.abs(d).mean())
