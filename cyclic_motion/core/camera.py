"""A pinhole camera in OpenCV's convention, and framing a walk with it.

Convention: camera coordinates ``X_c = R X + t`` with x right, y down, z forward
(into the scene); pixel ``(u, v) = (K X_c)[:2] / z``. Pixel centres are at
integer coordinates, as in OpenCV (``cv2.remap``, ``cv2.projectPoints``): the
image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` and pixel ``(i, j)`` is column
``i``, row ``j`` of the image array. Blender's normalised view coordinates
(``world_to_camera_view``) relate as ``u = x W - 0.5``, ``v = (1 - y) H - 0.5``.
"""

from dataclasses import dataclass

import numpy as np

from .errors import CyclicMotionError


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """A calibrated pinhole camera.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
        Intrinsics (fx, fy, cx, cy; no skew).
    R : ndarray, shape (3, 3)
        World-to-camera rotation.
    t : ndarray, shape (3,)
        World-to-camera translation.
    resolution : tuple of int
        (width, height) in pixels.
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    resolution: tuple

    def __post_init__(self):
        object.__setattr__(self, "K", np.asarray(self.K, dtype=np.float64).reshape(3, 3))
        object.__setattr__(self, "R", np.asarray(self.R, dtype=np.float64).reshape(3, 3))
        object.__setattr__(self, "t", np.asarray(self.t, dtype=np.float64).reshape(3))
        w, h = (int(v) for v in self.resolution)
        if w <= 0 or h <= 0:
            raise CyclicMotionError(f"camera resolution must be positive, got {self.resolution}")
        object.__setattr__(self, "resolution", (w, h))

    @property
    def centre(self):
        """ndarray, shape (3,): the camera centre in world coordinates."""
        return -self.R.T @ self.t

    def to_camera(self, points):
        """World points (..., 3) -> camera coordinates (..., 3)."""
        return np.asarray(points) @ self.R.T + self.t

    def project(self, points):
        """Project world points to pixels.

        Parameters
        ----------
        points : ndarray, shape (..., 3)

        Returns
        -------
        pixels : ndarray, shape (..., 2)
            (u, v), OpenCV pixel coordinates; meaningless where depth <= 0.
        depth : ndarray, shape (...)
            z in camera coordinates (distance along the optical axis).
        """
        return project_camera(self.K, self.to_camera(points))

    def in_frame(self, pixels, depth=None, margin=0.0):
        """bool array (...): pixel inside the image (by ``margin`` pixels) and in front."""
        w, h = self.resolution
        u, v = pixels[..., 0], pixels[..., 1]
        ok = (u >= margin - 0.5) & (u <= w - 0.5 - margin) & (v >= margin - 0.5) & (v <= h - 0.5 - margin)
        return ok if depth is None else ok & (depth > 0)

    def to_arrays(self):
        """dict: ``K``, ``R``, ``t``, ``resolution`` as arrays (truth.npz keys)."""
        return {"K": self.K.copy(), "R": self.R.copy(), "t": self.t.copy(),
                "resolution": np.array(self.resolution, dtype=np.int64)}

    @classmethod
    def from_arrays(cls, arrays):
        """Inverse of :meth:`to_arrays`."""
        return cls(arrays["K"], arrays["R"], arrays["t"], tuple(int(v) for v in np.asarray(arrays["resolution"])))


def project_camera(K, points_cam):
    """Pixels and depth of points already in camera coordinates.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    points_cam : ndarray, shape (..., 3)

    Returns
    -------
    pixels : ndarray, shape (..., 2)
    depth : ndarray, shape (...)
    """
    z = points_cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = points_cam[..., 0] / z, points_cam[..., 1] / z
    u = K[0, 0] * x + K[0, 1] * y + K[0, 2]
    v = K[1, 1] * y + K[1, 2]
    return np.stack([u, v], axis=-1), z


def look_at_rotation(eye, target, up=(0.0, 0.0, 1.0)):
    """World-to-camera rotation of a camera at ``eye`` looking at ``target``, image-up along ``up``.

    Returns
    -------
    ndarray, shape (3, 3)
        Rows: the camera's x (right), y (down), z (forward) axes in world coordinates.
    """
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:
        raise CyclicMotionError("camera looks along its up direction")
    x /= np.linalg.norm(x)
    return np.vstack([x, np.cross(z, x), z])


def look_at(eye, target, focal_px, resolution, up=(0.0, 0.0, 1.0), principal=None):
    """A camera at ``eye`` looking at ``target``.

    Parameters
    ----------
    eye, target : array_like, shape (3,)
    focal_px : float
        Focal length in pixels (square pixels).
    resolution : tuple of int
        (width, height).
    up : array_like, shape (3,)
        World direction that appears up in the image.
    principal : tuple of float, optional
        (cx, cy); the image centre ``(W/2 - 0.5, H/2 - 0.5)`` by default.

    Returns
    -------
    PinholeCamera
    """
    w, h = resolution
    cx, cy = (w / 2 - 0.5, h / 2 - 0.5) if principal is None else principal
    R = look_at_rotation(eye, target, up)
    K = np.array([[focal_px, 0.0, cx], [0.0, focal_px, cy], [0.0, 0.0, 1.0]])
    return PinholeCamera(K, R, -R @ np.asarray(eye, float), resolution)


@dataclass(frozen=True)
class Framing:
    """How :func:`frame_trajectory` placed the camera.

    Parameters
    ----------
    camera : PinholeCamera
    azimuth : float
        Degrees, counter-clockwise seen from above, from the walking direction
        to the direction from the walk's centre to the camera (90: the camera
        is on the walker's left and sees the walk from the side).
    distance : float
        Horizontal distance from the walk's centre to the camera, metres.
    min_height_fraction : float
        Smallest body height in the image over the frames, / image height.
    """

    camera: PinholeCamera
    azimuth: float
    distance: float
    min_height_fraction: float


#: Azimuths tried, in order of preference (side views first), when none is given.
AUTO_AZIMUTHS = (90.0, 75.0, 105.0, 60.0, 120.0, 45.0, 135.0, 30.0, 150.0, 15.0, 165.0, 0.0, 180.0)
#: Metres added to the default distance, in order of preference, when none is given.
AUTO_EXTRA_DISTANCES = (0.0, 2.0, 5.0, 10.0)


def _frame_one(points, resolution, heading, azimuth, distance, height, margin, extra=0.0):
    centre = 0.5 * (points.reshape(-1, 3).min(axis=0) + points.reshape(-1, 3).max(axis=0))
    a = np.radians(azimuth)
    c, s = np.cos(a), np.sin(a)
    to_cam = np.array([c * heading[0] - s * heading[1], s * heading[0] + c * heading[1], 0.0])
    flat = points.reshape(-1, 3)
    if distance is None:
        along = (flat - centre) @ to_cam
        # Far enough that the nearest body point stays 2.5 m away and the
        # perspective change along the walk stays mild.
        distance = max(4.5, float(along.max()) + 2.5) + extra
    eye = centre + distance * to_cam
    eye[2] = centre[2] + height
    R = look_at_rotation(eye, centre)
    pc = (flat - eye) @ R.T
    if np.any(pc[:, 2] <= 0.1):
        raise CyclicMotionError(f"camera at distance {distance:g} m is inside the walk; increase the distance")
    x, y = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    w, h = resolution
    mx, my = margin * w, margin * h
    f = min((w - 2 * mx) / (x.max() - x.min()), (h - 2 * my) / (y.max() - y.min()))
    # The principal point centres the walk's image: shifting the sensor (a
    # Blender camera's shift) frames tighter than turning the camera.
    cx = w / 2 - 0.5 - f * 0.5 * (x.max() + x.min())
    cy = h / 2 - 0.5 - f * 0.5 * (y.max() + y.min())
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    cam = PinholeCamera(K, R, -R @ eye, resolution)
    uv, _ = cam.project(points)
    heights = uv[..., 1].max(axis=1) - uv[..., 1].min(axis=1)
    return Framing(cam, float(azimuth), float(distance), float(heights.min() / h))


def frame_trajectory(points, resolution, azimuth=None, distance=None, height=0.35, margin=0.04,
                     min_height_fraction=0.4, facing=None):
    """A static camera that keeps the whole body of every frame in view.

    The camera stands at ``distance`` from the centre of the walk's bounding
    box, at ``azimuth`` from the walking direction, ``height`` above the box's
    middle, looking at the centre; the focal length and principal point are the
    largest and most centred that keep every point inside the image by
    ``margin`` (a fraction of each dimension).

    Parameters
    ----------
    points : ndarray, shape (F, P, 3)
        World points of the body (Z up) at every frame, e.g. limb surface samples.
    resolution : tuple of int
        (width, height).
    azimuth : float, optional
        Degrees (see :class:`Framing`). When omitted, :data:`AUTO_AZIMUTHS`
        are tried in order.
    distance : float, optional
        Metres. When omitted: 2.5 m beyond the nearest body point, at least
        4.5 m, plus one of :data:`AUTO_EXTRA_DISTANCES`. Placements are tried
        from the side view and the nearest camera outwards (15 degrees count as
        much as 2.5 m); the first whose smallest body height reaches
        ``min_height_fraction`` of the image is taken, else the one with the largest.
    height : float
        Eye height above the body's middle height, metres.
    margin : float
    min_height_fraction : float
    facing : array_like, shape (2,), optional
        The walker's horizontal facing direction, the heading when the body
        moves less than 0.2 m (walking on the spot, a single frame).

    Returns
    -------
    Framing

    Raises
    ------
    CyclicMotionError
        For empty or non-finite points, or a distance inside the walk.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[-1] != 3 or points.size == 0 or not np.isfinite(points).all():
        raise CyclicMotionError("framing needs finite body points of shape (F, P, 3)")
    if distance is not None and not (np.isfinite(distance) and distance > 0):
        raise CyclicMotionError(f"camera distance must be positive, got {distance}")
    mid = points.mean(axis=1)[:, :2]
    heading = mid[-1] - mid[0]
    if np.linalg.norm(heading) < 0.2:
        heading = np.array([1.0, 0.0]) if facing is None else np.asarray(facing, dtype=np.float64)[:2]
    heading = heading / max(np.linalg.norm(heading), 1e-12)
    azimuths = AUTO_AZIMUTHS if azimuth is None else (azimuth,)
    extras = AUTO_EXTRA_DISTANCES if distance is None else (0.0,)
    # Side views and near cameras first, traded 15 degrees against 2.5 m: a
    # near oblique view distorts more, a far one approaches a telephoto view.
    order = sorted(((az, ex) for az in azimuths for ex in extras), key=lambda c: abs(c[0] - 90) / 15 + c[1] / 2.5)
    best = None
    for az, extra in order:
        fr = _frame_one(points, resolution, heading, az, distance, height, margin, extra)
        if fr.min_height_fraction >= min_height_fraction:
            return fr
        if best is None or fr.min_height_fraction > best.min_height_fraction:
            best = fr
    return best


def camera_from_view(resolution, height, fov=None, focal_px=None, tilt=None, horizon_row=None, roll=0.0):
    """A pinhole camera from what a person knows of a shot: field of view, height, tilt (or horizon row).

    World axes as everywhere in the project: Z up, the floor at Z = 0. The
    camera stands at (0, 0, ``height``) and looks along world +Y, tilted down
    by ``tilt`` degrees and rolled by ``roll`` degrees about its axis.

    Parameters
    ----------
    resolution : tuple of int
        (width, height) in pixels.
    height : float
        Camera height above the floor, metres (> 0).
    fov : float, optional
        Horizontal field of view, degrees (0, 180); or give ``focal_px``.
    focal_px : float, optional
        Focal length in pixels (square pixels).
    tilt : float, optional
        Degrees below the horizontal (-89, 89); or give ``horizon_row``.
    horizon_row : float, optional
        The image row of the horizon (the vanishing line of the floor): the
        tilt follows from it, ``tan(tilt) = (c_y - row) / f``.
    roll : float
        Degrees about the optical axis (clockwise in the image for positive roll).

    Returns
    -------
    PinholeCamera

    Raises
    ------
    ValueError
        For a missing or out-of-range quantity, naming it.
    """
    w, h = (int(v) for v in resolution)
    if w < 1 or h < 1:
        raise ValueError(f"resolution must be positive, got {w}x{h}")
    if (fov is None) == (focal_px is None):
        raise ValueError("give the field of view or the focal length in pixels (one of them)")
    if fov is not None:
        if not 0 < fov < 180:
            raise ValueError(f"field of view must be in (0, 180) degrees, got {fov}")
        f = 0.5 * w / np.tan(np.radians(fov) / 2)
    else:
        if not focal_px > 0:
            raise ValueError(f"focal length must be positive, got {focal_px}")
        f = float(focal_px)
    if not height > 0:
        raise ValueError(f"camera height must be positive, got {height}")
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    if (tilt is None) == (horizon_row is None):
        raise ValueError("give the tilt or the horizon row (one of them)")
    t = np.radians(tilt) if tilt is not None else np.arctan2(cy - float(horizon_row), f)
    if not abs(t) < np.radians(89):
        raise ValueError(f"tilt must be within 89 degrees of the horizontal, got {np.degrees(t):.1f}")
    forward = np.array([0.0, np.cos(t), -np.sin(t)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)          # OpenCV axes: right x down = forward
    R = np.stack([right, down, forward])
    c, s = np.cos(np.radians(roll)), np.sin(np.radians(roll))
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    return PinholeCamera(K, R, -R @ np.array([0.0, 0.0, float(height)]), (w, h))
