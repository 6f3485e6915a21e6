"""Measurements that hold the body's distance from the camera (options of the tracker).

The paper's likelihood compares image texture between frames; sliding the body
along the viewing ray barely changes it (DESIGN.md, feasibility prototype).
Two terms constrain depth with things that are measured, not guessed:

* :class:`GroundTerm` — the walker's feet are on a known floor: the lowest
  foot surface sample lies on the floor plane (a Gaussian in its height). The
  camera looks down on the floor, so moving along the ray changes the foot
  height.
* :class:`SilhouetteTerm` — a two-sided silhouette from a static-camera
  background model: body points off the foreground are penalised (chamfer
  distance to the foreground, truncated) *and* foreground the body does not
  reach is penalised (how far the foreground's top, bottom, left and right
  extents lie beyond the body's). A one-sided term rewards a small, far body; the extents make the
  image height of the body — which scales as 1 / depth — a measurement.
"""

import cv2
import numpy as np

from .likelihood import bilinear, project


class GroundTerm:
    """Log-density of the lowest foot point's height above the floor.

    Parameters
    ----------
    R, t : ndarray
        World-to-camera rotation (3, 3) and translation (3,); world Z is up.
    floor : float
        World Z of the floor, metres.
    sigma : float
        Metres (default 2 cm: the gap between the sole and the floor in walking).
    """

    def __init__(self, R, t, floor, sigma=0.02):
        self.up = np.asarray(R, dtype=np.float64)[:, 2].astype(np.float32)  # world Z in camera coordinates
        self.offset = float(np.asarray(t, dtype=np.float64) @ np.asarray(R, dtype=np.float64)[:, 2])
        self.floor = float(floor)
        self.sigma = float(sigma)

    def heights(self, foot_points):
        """World heights (Z) of camera-coordinate points (F, S, 3, N): shape (F, S, N)."""
        # Z_world = (R^T (p - t))_z = R[:, 2] . p - R[:, 2] . t
        return np.einsum("k,fskn->fsn", self.up, foot_points) - self.offset

    def __call__(self, foot_points):
        """Log-density per particle, shape (N,), from the feet's points (F, S, 3, N)."""
        low = self.heights(foot_points).min(axis=(0, 1))
        return -0.5 * ((low - self.floor) / self.sigma) ** 2


class SilhouetteTerm:
    """Two-sided silhouette term against a median background.

    The background is the per-pixel median of all frames (the camera is
    static and the walker crosses the view, so each pixel shows the background
    in most frames; an offline tracker reads the clip first anyway). The
    foreground is ``|I - B| > threshold`` (threshold: 4 robust standard
    deviations of ``|I - B|`` over the clip, at least 0.04), opened and closed,
    restricted to its largest connected component.

    Parameters
    ----------
    frames : ndarray, shape (F, H, W, 3) uint8 or (F, H, W) float32
        Colour frames (separate the walker from the background far better
        than grey) or greyscale in [0, 1], at the working resolution.
    K : ndarray, shape (3, 3)
        At the frames' resolution.
    sigma_px : float
        Pixel scale of both sides (default 3 px at 640x480, scaled with the width).
    """

    def __init__(self, frames, K, sigma_px=None):
        self.K = np.asarray(K, dtype=np.float64)
        frames = np.asarray(frames)
        self.background = np.median(frames, axis=0).astype(np.float32)
        h, w = frames.shape[1:3]
        self.sigma_px = float(sigma_px) if sigma_px is not None else 3.0 * w / 640.0
        diffs = [self._difference(f) for f in frames]
        mad = float(np.median(np.stack(diffs[:: max(1, len(diffs) // 20)])))
        self.threshold = max(4.0 * 1.4826 * mad, 0.04)
        self._masks = [self._mask(d) for d in diffs]

    def _difference(self, frame):
        """|I - B| in [0, 1], the largest over colour channels."""
        d = np.abs(frame.astype(np.float32) - self.background)
        if d.ndim == 3:
            d = d.max(axis=2)
        return d / 255.0 if np.asarray(frame).dtype == np.uint8 else d

    def _mask(self, diff):
        m = (diff > self.threshold).astype(np.uint8)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
        m = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_OPEN, k), cv2.MORPH_CLOSE, k)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(m)
        if n <= 1:
            return None
        big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        fg = labels == big
        ys, xs = np.nonzero(fg)
        extents = np.array([xs.min(), xs.max(), ys.min(), ys.max()], dtype=np.float32)
        dist = cv2.distanceTransform((~fg).astype(np.uint8), cv2.DIST_L2, 3)
        return dist, extents

    def mask(self, t):
        """Foreground of frame ``t`` as bool (H, W), or None."""
        m = self._masks[t]
        return None if m is None else m[0] == 0

    def __call__(self, t, points, axes, radii, projected=None, projected_axes=None):
        """Log-density per particle, shape (N,).

        Parameters
        ----------
        t : int
            Frame.
        points : ndarray, shape (L, S, 3, N)
            Surface samples, camera coordinates (every third one is read).
        axes : ndarray, shape (L, 2, 3, N)
            Limb axes, camera coordinates: the body's extents are those of its
            projected axes widened by the limbs' radii.
        radii : ndarray, shape (L, 2)
            Lateral radii at the axis ends, metres.
        projected : tuple of ndarray, shape (L, S, N) each, optional
            ``project(self.K, points)`` if the caller has it already.
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional
            ``project(self.K, axes)`` likewise.

        A frame without foreground contributes 0.
        """
        m = self._masks[t]
        if m is None:
            return np.zeros(points.shape[-1], dtype=np.float32)
        dist, ext = m
        if projected is None:
            u, v, _ = project(self.K, points[:, ::3])
        else:
            u, v = projected[0][:, ::3], projected[1][:, ::3]
        u, v = u.reshape(-1, u.shape[-1]), v.reshape(-1, v.shape[-1])
        # Truncated at 3 sigma: a body part the mask misses (a limb as dark as
        # the box behind it) costs the same for every pose instead of pulling.
        off = np.minimum(bilinear(dist, u, v), 3.0 * self.sigma_px)
        s2 = 2.0 * self.sigma_px**2
        inside = -(off**2).mean(axis=0) / s2
        # Foreground beyond the body's extent on any side; none for a body
        # larger than the mask (holes in the mask are common, spurious blobs
        # were removed with all but the largest component).
        au, av, az = project(self.K, axes) if projected_axes is None else projected_axes   # (L, 2, N)
        r = np.float32(self.K[0, 0]) * np.asarray(radii, np.float32)[..., None] / np.maximum(az, 1e-3)
        beyond = np.stack([(au - r).min(axis=(0, 1)) - ext[0], ext[1] - (au + r).max(axis=(0, 1)),
                           (av - r).min(axis=(0, 1)) - ext[2], ext[3] - (av + r).max(axis=(0, 1))])
        outside = -(np.maximum(beyond, 0.0) ** 2).sum(axis=0) / s2
        return inside + outside
