"""Pose-bone rotation channels (Blender's rotation modes) to and from rotation matrices.

Blender names an Euler mode by the axis applied first: mode ``'XYZ'`` is
``R = Rz @ Ry @ Rx``, composition order ``"ZYX"`` here. ``rotation_euler`` is
indexed by axis (x, y, z) whatever the mode.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import SequenceError
from .rotations import euler_to_matrix, matrix_to_euler, matrix_to_quaternion, nan_unwrap, quaternion_to_matrix

EULER_MODES = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def rotation_property(mode):
    """The pose-bone property keyed for a rotation mode."""
    if mode == "QUATERNION":
        return "rotation_quaternion"
    if mode == "AXIS_ANGLE":
        return "rotation_axis_angle"
    if mode in EULER_MODES:
        return "rotation_euler"
    raise SequenceError(f"unknown rotation mode {mode!r}")


def basis_to_channels(R, mode):
    """Channel values of rotation matrices in a bone's rotation mode.

    Parameters
    ----------
    R : ndarray, shape (T, 3, 3)
        Pose-basis rotations over time.
    mode : str
        Blender rotation mode.

    Returns
    -------
    prop : str
        ``rotation_euler``, ``rotation_quaternion`` or ``rotation_axis_angle``.
    values : ndarray, shape (T, 3) or (T, 4)
        Euler angles unwrapped in time; quaternions (w, x, y, z) sign-continuous;
        axis-angle (angle, x, y, z).
    """
    prop = rotation_property(mode)
    if mode == "QUATERNION":
        return prop, matrix_to_quaternion(R)
    if mode == "AXIS_ANGLE":
        rv = Rotation.from_matrix(R).as_rotvec()
        angle = np.linalg.norm(rv, axis=1)
        axis = np.where(angle[:, None] > 1e-12, rv / np.maximum(angle, 1e-300)[:, None], [0.0, 1.0, 0.0])
        return prop, np.column_stack([angle, axis])
    order = mode[::-1]
    e = nan_unwrap(matrix_to_euler(R, order))
    values = np.empty_like(e)
    for k, axis in enumerate(order):
        values[:, "XYZ".index(axis)] = e[:, k]
    return prop, values


def channels_to_basis(values, mode):
    """Rotation matrices from channel values (inverse of :func:`basis_to_channels`).

    Parameters
    ----------
    values : ndarray, shape (T, 3) or (T, 4)
        NaN rows give NaN matrices.
    mode : str

    Returns
    -------
    ndarray, shape (T, 3, 3)
    """
    values = np.asarray(values, dtype=np.float64)
    bad = np.isnan(values).any(axis=1)
    v = np.where(bad[:, None], 0.0, values)
    if mode == "QUATERNION":
        v[bad, 0] = 1.0
        R = quaternion_to_matrix(v)
    elif mode == "AXIS_ANGLE":
        axis = v[:, 1:]
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        axis = np.where(norm > 1e-12, axis / np.maximum(norm, 1e-300), [0.0, 1.0, 0.0])
        R = Rotation.from_rotvec(axis * v[:, :1]).as_matrix()
    else:
        rotation_property(mode)
        order = mode[::-1]
        R = euler_to_matrix(np.stack([v[:, "XYZ".index(a)] for a in order], axis=1), order)
    R[bad] = np.nan
    return R
