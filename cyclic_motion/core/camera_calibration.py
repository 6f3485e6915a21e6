"""Cameras from calibration files that other tools write (no bpy, no cv2).

The TOML format of Pose2Sim, Sports2D and similar OpenCV-based tools holds one
table per camera with ``size`` (width, height), ``matrix`` (K), ``distortions``,
``rotation`` (a Rodrigues vector) and ``translation`` (metres), in OpenCV's
convention ``X_c = R X + t`` with x right, y down, z forward: the project's own
(``core/camera.py``). Their world is Z up with the ground at Z = 0, as the
project's is, so ``floor`` is 0 unless the user says otherwise.

A video shipped or tracked at another size than the calibration's (a
downscaled copy, say) keeps its camera if the aspect ratio is the same: K is
scaled about the pixel grid, the rotation and translation stay.
"""

import tomllib

import numpy as np
from scipy.spatial.transform import Rotation

from .camera import PinholeCamera
from .errors import CyclicMotionError

#: Distortion coefficients below this are taken as none (the pinhole model has no distortion).
DISTORTION_TOLERANCE = 1e-6


def read_calibration_toml(path, camera=None, resolution=None):
    """The pinhole camera of one table of a calibration TOML.

    Parameters
    ----------
    path : str
        The TOML file.
    camera : str, optional
        Its table name; needed only when the file holds several cameras.
    resolution : tuple of int, optional
        (width, height) of the video to be tracked, when it differs from the
        calibration's size: K is scaled to it (same aspect ratio only).

    Returns
    -------
    PinholeCamera

    Raises
    ------
    CyclicMotionError
        Naming the file, the table and the key that is missing or wrong.
    """
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise CyclicMotionError(f"{path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CyclicMotionError(f"{path}: not a TOML file ({exc})") from None
    tables = {k: v for k, v in doc.items() if isinstance(v, dict) and "matrix" in v}
    if not tables:
        raise CyclicMotionError(f"{path}: no camera table (a table with 'matrix', 'rotation', 'translation', 'size')")
    if camera is None:
        if len(tables) > 1:
            raise CyclicMotionError(f"{path}: {len(tables)} cameras ({', '.join(tables)}); say which one")
        camera = next(iter(tables))
    if camera not in tables:
        raise CyclicMotionError(f"{path}: no camera '{camera}' (it has {', '.join(tables)})")
    table = tables[camera]
    where = f"{path} [{camera}]"

    def array(key, shape):
        if key not in table:
            raise CyclicMotionError(f"{where}: no '{key}'")
        value = np.asarray(table[key], dtype=np.float64)
        if value.shape != shape or not np.all(np.isfinite(value)):
            raise CyclicMotionError(f"{where}: '{key}' must be {shape} finite numbers, got {value.shape}")
        return value

    K = array("matrix", (3, 3))
    rvec = array("rotation", (3,))
    t = array("translation", (3,))
    size = array("size", (2,))
    if table.get("fisheye", False):
        raise CyclicMotionError(f"{where}: a fisheye camera; the tracker's camera is a pinhole")
    dist = np.asarray(table.get("distortions", []), dtype=np.float64)
    if dist.size and np.max(np.abs(dist)) > DISTORTION_TOLERANCE:
        raise CyclicMotionError(f"{where}: lens distortion {dist.tolist()}; undistort the video first "
                                "(cv2.undistort) and give its camera without distortion")
    width, height = (int(round(v)) for v in size)
    if resolution is not None and tuple(resolution) != (width, height):
        sx, sy = resolution[0] / width, resolution[1] / height
        # A size within a pixel of the scaled one is the scaled image cropped to even (video encoders do so):
        # the pixels stay square.
        if abs(height * sx - resolution[1]) <= 1.0:
            sy = sx
        elif abs(width * sy - resolution[0]) <= 1.0:
            sx = sy
        if abs(sx - sy) > 0.01 * max(sx, sy):
            raise CyclicMotionError(f"{where}: calibrated at {width}x{height}, the video is "
                                    f"{resolution[0]}x{resolution[1]}: another aspect ratio")
        # Pixel centres: continuous coordinate c in the old grid is (c + 0.5) s - 0.5 in the new.
        S = np.array([[sx, 0.0, 0.5 * (sx - 1.0)], [0.0, sy, 0.5 * (sy - 1.0)], [0.0, 0.0, 1.0]])
        K = S @ K
        width, height = resolution
    R = Rotation.from_rotvec(rvec).as_matrix()
    return PinholeCamera(K, R, t, (int(width), int(height)))
