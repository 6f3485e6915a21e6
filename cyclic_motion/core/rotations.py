"""Rotation matrices and Euler angles, vectorised over any leading dimensions.

Euler convention: an order string lists the axes in the order of *composition*,
BVH style: ``order="ZYX"`` with angles ``(z, y, x)`` means
``R = Rz(z) @ Ry(y) @ Rx(x)`` (acting on column vectors). Blender names the same
rotation by the reversed string (Blender's ``'XYZ'`` mode), see
:func:`blender_mode`.
"""

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def axis_rotation(axis, angle):
    """Rotation matrices about one coordinate axis.

    Parameters
    ----------
    axis : {"X", "Y", "Z"}
    angle : array_like, shape (...)
        Radians.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    i = _AXIS[axis]
    j, k = (i + 1) % 3, (i + 2) % 3
    R[..., i, i] = 1.0
    R[..., j, j] = c
    R[..., k, k] = c
    R[..., j, k] = -s
    R[..., k, j] = s
    return R


def euler_to_matrix(angles, order):
    """Compose Euler angles into rotation matrices.

    Parameters
    ----------
    angles : array_like, shape (..., len(order))
        Radians, one per axis of ``order``.
    order : str
        Axes in composition order, e.g. ``"ZYX"``; 1 to 3 letters.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    angles = np.asarray(angles, dtype=np.float64)
    R = None
    for n, axis in enumerate(order):
        Ra = axis_rotation(axis, angles[..., n])
        R = Ra if R is None else R @ Ra
    if R is None:
        R = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    return R


def matrix_to_euler(R, order):
    """Decompose rotation matrices into Tait–Bryan angles of ``order``.

    The inverse of :func:`euler_to_matrix` for three distinct axes (scipy's
    intrinsic convention is the same composition), returning the solution whose
    middle angle lies in [-pi/2, pi/2]; at gimbal lock the third angle is 0.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    order : str
        Three distinct axes in composition order.

    Returns
    -------
    ndarray, shape (..., 3)
        Radians in (-pi, pi]; NaN where the matrix has a NaN (missing data).
    """
    R = np.asarray(R, dtype=np.float64)
    lead = R.shape[:-2]
    if R.size == 0:
        return np.zeros(lead + (3,))
    flat = R.reshape(-1, 3, 3)
    bad = np.isnan(flat).any(axis=(1, 2))
    if bad.any():
        flat = flat.copy()
        flat[bad] = np.eye(3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock is handled by scipy
        e = Rotation.from_matrix(flat).as_euler(order.upper())
    e[bad] = np.nan
    return e.reshape(lead + (3,))


def euler_near(R, order, reference):
    """:func:`matrix_to_euler`, choosing per rotation the angles nearest ``reference``.

    Every rotation has two Tait-Bryan decompositions, ``(a, b, c)`` and
    ``(a + pi, pi - b, c + pi)``, each up to multiples of 2 pi;
    :func:`matrix_to_euler` returns the one with the middle angle in
    [-pi/2, pi/2]. A slightly changed rotation should keep the angles it had,
    whichever branch they were on, so that curves stay continuous.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    order : str
    reference : array_like, shape (..., 3)
        Angles (radians) to stay near.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    ref = np.asarray(reference, dtype=np.float64)
    a = matrix_to_euler(R, order)
    b = np.stack([a[..., 0] + np.pi, np.pi - a[..., 1], a[..., 2] + np.pi], axis=-1)

    def near(e):
        return e + 2.0 * np.pi * np.round((ref - e) / (2.0 * np.pi))

    a, b = near(a), near(b)
    use_b = (np.abs(b - ref).sum(axis=-1) < np.abs(a - ref).sum(axis=-1))[..., None]
    return np.where(use_b, b, a)


def nan_unwrap(x, axis=0):
    """``numpy.unwrap`` that steps over NaN instead of spreading it.

    Parameters
    ----------
    x : ndarray, shape (T, ...)
        Angles in radians, NaN where missing.
    axis : int
        Time axis.

    Returns
    -------
    ndarray, same shape
        Unwrapped along ``axis`` using only the valid samples; NaN stays NaN.
    """
    x = np.moveaxis(np.array(x, dtype=np.float64), axis, 0)
    flat = x.reshape(x.shape[0], -1)
    valid = ~np.isnan(flat)
    if valid.all():
        out = np.unwrap(flat, axis=0)
    else:
        out = flat.copy()
        for col in range(flat.shape[1]):
            v = valid[:, col]
            if v.sum() > 1:
                out[v, col] = np.unwrap(flat[v, col])
    return np.moveaxis(out.reshape(x.shape), 0, axis)


def blender_mode(order):
    """Blender's rotation mode string for a composition order (``"ZYX"`` -> ``"XYZ"``)."""
    return order[::-1]


def quaternion_to_matrix(q):
    """Rotation matrices of (w, x, y, z) quaternions (normalised first).

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quaternion(R):
    """(w, x, y, z) unit quaternions of rotation matrices, sign made continuous in time.

    Parameters
    ----------
    R : array_like, shape (T, ..., 3, 3)

    Returns
    -------
    ndarray, shape (T, ..., 4)
        ``w >= 0`` at the first frame; each later frame takes the sign closer to
        the previous one, so F-curves do not flip.
    """
    R = np.asarray(R, dtype=np.float64)
    lead = R.shape[:-2]
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1).reshape(lead + (4,))
    if q.ndim >= 2 and q.shape[0] > 0:
        q[0] *= np.where(q[0, ..., :1] < 0, -1.0, 1.0)
        for t in range(1, q.shape[0]):
            flip = np.sum(q[t] * q[t - 1], axis=-1, keepdims=True) < 0
            q[t] = np.where(flip, -q[t], q[t])
    return q


def rotation_between(a, b):
    """The smallest rotation taking direction ``a`` onto direction ``b``.

    Parameters
    ----------
    a, b : array_like, shape (3,)
        Non-zero vectors.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -1.0 + 1e-12:
        # Opposite: rotate by pi about any axis perpendicular to a.
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)
