"""Measurements that hold the body's distance from the camera (options of the tracker).

The paper's likelihood compares image texture between frames; sliding the body
along the viewing ray barely changes it (DESIGN.md, feasibility prototype).
Two terms constrain depth with things that are measured, not guessed:

* :class:`GroundTerm` — the walker's feet are on a known floor: the feet's
  lowest rim vertex lies on the floor plane (a Gaussian in its height). The
  camera looks down on the floor, so moving along the ray changes the foot
  height.
* :class:`SilhouetteTerm` — a two-sided silhouette from a static-camera
  background model: body points off the foreground are penalised (chamfer
  distance to the foreground, truncated) *and* foreground the body does not
  reach is penalised (how far points of the foreground's outline lie outside
  the body's projected limbs). A one-sided term rewards a small, far body; the
  second side makes the image size of the body — which scales as 1 / depth —
  a measurement. Its :meth:`~SilhouetteTerm.feet_row` and
  :meth:`~SilhouetteTerm.head_row` put the body's lowest and highest image rows
  on the foreground's lower and upper edges.
"""

from typing import NamedTuple

import cv2
import numpy as np

from .kernels import outline_distances
from .likelihood import bilinear, project

#: Foreground components kept beside the largest: at least this many pixels and this fraction of it.
MIN_COMPONENT_PX = 20
MIN_COMPONENT_FRACTION = 0.02


class Foreground(NamedTuple):
    """One frame's foreground, as :class:`SilhouetteTerm` measures against it.

    Parameters
    ----------
    dist : ndarray, shape (H, W), float32
        Distance to the foreground (0 on it).
    samples : ndarray, shape (2, n_fg), float32
        Outline pixels (x, y), evenly spaced along the outline.
    outline_px : float
        Length of the outline in pixels.
    area : float
        Foreground pixels.
    bottom, top : float
        The foreground's lowest and highest image rows (its lower and upper edges,
        pixel centres at integers).
    """

    dist: np.ndarray
    samples: np.ndarray
    outline_px: float
    area: float
    bottom: float
    top: float


class GroundTerm:
    """Log-density of the lowest foot point's height above the floor.

    Parameters
    ----------
    R, t : ndarray
        World-to-camera rotation (3, 3) and translation (3,); world Z is up.
    floor : float
        World Z of the floor, metres.
    sigma : float
        Metres (the spread of the feet's lowest point over a walk's frames).
    """

    def __init__(self, R, t, floor, sigma=0.01):
        self.up = np.asarray(R, dtype=np.float64)[:, 2].astype(np.float32)  # world Z in camera coordinates
        self.offset = float(np.asarray(t, dtype=np.float64) @ np.asarray(R, dtype=np.float64)[:, 2])
        self.floor = float(floor)
        self.sigma = float(sigma)

    def up_direction(self, K=None):
        """``u`` with world height ``Z = u . p - offset`` for camera points ``p``, or for ``K p`` with ``K``; (3,) float32.

        The height is linear in ``K p`` too: ``(K^-T up) . (K p)``
        (:class:`~cyclic_motion.tracking.pose_batch.SurfacePlacer` places the
        points with ``K`` folded in).
        """
        return self.up if K is None else (np.linalg.inv(np.asarray(K, np.float64)).T @ self.up).astype(np.float32)

    def heights(self, foot_points, K=None):
        """World heights (Z) of camera-coordinate points (..., 3, N), or of ``K`` times them: shape (..., N)."""
        # Z_world = (R^T (p - t))_z = R[:, 2] . p - R[:, 2] . t
        return np.einsum("k,...kn->...n", self.up_direction(K), foot_points) - self.offset

    def log_density(self, low):
        """Log-density per particle from the lowest foot point's world height ``low`` (N,)."""
        return -0.5 * ((low - self.floor) / self.sigma) ** 2

    def __call__(self, foot_points, K=None):
        """Log-density per particle, shape (N,), from the feet's points (F, S, 3, N) (see :meth:`heights`)."""
        return self.log_density(self.heights(foot_points, K).min(axis=(0, 1)))


class SilhouetteTerm:
    """Two-sided silhouette term against a median background.

    The background is the per-pixel median of all frames (the camera is
    static and the walker crosses the view, so each pixel shows the background
    in most frames; an offline tracker reads the clip first anyway). The
    foreground is ``|I - B| > threshold`` (threshold: 4 robust standard
    deviations of ``|I - B|`` over the clip, at least 0.04), opened and closed,
    restricted to its large connected components (the head often separates
    from the torso at the neck; specks of noise do not survive).

    The term stands for the per-pixel silhouette likelihood (the area of the
    symmetric difference between the body's projection and the foreground) in
    soft form, estimated from samples on both sides:

    * body on background: every ``stride``-th surface point's distance to the
      foreground (distance transform of the mask), truncated at 3 sigma_px;
    * foreground off the body: ``n_fg`` points spread evenly along the
      foreground's outline, each's image distance to the nearest limb (its
      projected axis segment less its projected radius), truncated likewise.
      Where the body leaves foreground uncovered, part of the outline lies
      outside it.

    Each side's mean cost ``d^2 / (2 sigma_px^2)`` is scaled by the number of
    roughly independent pixel measurements it stands for: the foreground's
    area in sigma_px x sigma_px patches for the body side, its outline's
    length in sigma_px for the outline side. Both scales are set by the
    frame, not by the particle: scaling the body side by the body's own
    projected area would reward a smaller, farther body, the bias of a
    one-sided term (DESIGN.md). With both sides the image size of the body,
    which scales as 1 / depth, is measured.

    Parameters
    ----------
    frames : ndarray, shape (F, H, W, 3) uint8 or (F, H, W) float32
        Colour frames (separate the walker from the background far better
        than grey) or greyscale in [0, 1], at the working resolution.
    K : ndarray, shape (3, 3)
        At the frames' resolution.
    sigma_px : float
        Pixel scale of both sides (default 3 px at 640x480, scaled with the width).
    n_fg : int
        Foreground samples per frame.
    stride : int
        Every ``stride``-th body surface point is read.
    """

    def __init__(self, frames, K, sigma_px=None, n_fg=32, stride=3):
        self.K = np.asarray(K, dtype=np.float64)
        frames = np.asarray(frames)
        self.background = np.median(frames, axis=0).astype(np.float32)
        h, w = frames.shape[1:3]
        self.sigma_px = float(sigma_px) if sigma_px is not None else 3.0 * w / 640.0
        self.n_fg, self.stride = int(n_fg), int(stride)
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
        """The :class:`Foreground` of one frame, or None without any."""
        m = (diff > self.threshold).astype(np.uint8)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
        m = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_OPEN, k), cv2.MORPH_CLOSE, k)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(m)
        if n <= 1:
            return None
        area = stats[1:, cv2.CC_STAT_AREA]
        keep = 1 + np.nonzero(area >= max(MIN_COMPONENT_PX, MIN_COMPONENT_FRACTION * area.max()))[0]
        fg = np.isin(labels, keep)
        dist = cv2.distanceTransform((~fg).astype(np.uint8), cv2.DIST_L2, 3)
        # The foreground's outline, sampled evenly along its length: where the body
        # leaves foreground uncovered, some of the outline lies outside the body.
        contours, _ = cv2.findContours(fg.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        outline = np.concatenate([c[:, 0, :] for c in contours]).astype(np.float32)   # (P, 2) x, y
        pick = np.linspace(0, len(outline), min(self.n_fg, len(outline)), endpoint=False).astype(int)
        samples = outline[pick].T
        rows = np.nonzero(fg.any(axis=1))[0]
        return Foreground(dist, samples, float(len(outline)), float(fg.sum()), float(rows.max()) + 0.5,
                          float(rows.min()) - 0.5)

    def distance(self, t):
        """Distance (pixels) to the foreground of frame ``t``, (H, W) float32 (0 on it), or None without any."""
        m = self._masks[t]
        return None if m is None else m.dist

    def bottom(self, t):
        """The foreground's lowest image row in frame ``t`` (its lower edge), or None without foreground."""
        m = self._masks[t]
        return None if m is None else m.bottom

    def top(self, t):
        """The foreground's highest image row in frame ``t`` (its upper edge), or None without foreground."""
        m = self._masks[t]
        return None if m is None else m.top

    def feet_row(self, t, row, sigma):
        """Log-density of the feet's lowest image row ``row`` (N,) on the lower edge of frame ``t``'s foreground.

        N(0, ``sigma`` pixels); 0 for a frame without foreground.
        """
        return _on_edge(row, self.bottom(t), sigma)

    def head_row(self, t, row, sigma):
        """Log-density of the head's highest image row ``row`` (N,) on the upper edge of frame ``t``'s foreground.

        N(0, ``sigma`` pixels); 0 for a frame without foreground.
        """
        return _on_edge(row, self.top(t), sigma)

    def mask(self, t):
        """Foreground of frame ``t`` as bool (H, W), or None."""
        m = self._masks[t]
        return None if m is None else m.dist == 0

    def __call__(self, t, points, axes, radii, projected=None, projected_axes=None):
        """Log-density per particle, shape (N,).

        Parameters
        ----------
        t : int
            Frame.
        points : ndarray, shape (L, S, 3, N), or None
            Surface samples, camera coordinates (unused, may be None, with ``projected``).
        axes : ndarray, shape (L, 2, 3, N)
            Limb axes, camera coordinates.
        radii : ndarray, shape (L, 2)
            Lateral radii at the axis ends, metres.
        projected : tuple of ndarray, shape (L, S, N) each, optional
            ``project(self.K, points)`` if the caller has it already.
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional
            ``project(self.K, axes)`` likewise.

        A frame without foreground contributes 0.
        """
        if projected is None:
            u, v, _ = project(self.K, points[:, :: self.stride])
        else:
            u, v = projected[0][:, :: self.stride], projected[1][:, :: self.stride]
        u, v = u.reshape(-1, u.shape[-1]), v.reshape(-1, v.shape[-1])
        return self.combine(t, self.body_cost(t, u, v), u.shape[0], axes, radii, projected_axes)

    def body_cost(self, t, u, v):
        """Sum of the squared truncated distances to the foreground of body points, per particle.

        Parameters
        ----------
        t : int
        u, v : ndarray, shape (P, N)
            Pixels of the body points to count (every ``stride``-th of a limb's).

        Returns
        -------
        ndarray, shape (N,), float32
            0 for a frame without foreground.
        """
        m = self._masks[t]
        if m is None:
            return np.zeros(u.shape[-1], dtype=np.float32)
        off = np.minimum(bilinear(m.dist, u, v), np.float32(3.0 * self.sigma_px))
        off *= off
        return off.sum(axis=0)

    def combine(self, t, body_sum, body_count, axes, radii, projected_axes=None):
        """The term from the body side's :meth:`body_cost` (summed over ``body_count`` points) and the outline side.

        Parameters
        ----------
        t : int
        body_sum : ndarray, shape (N,)
        body_count : int
        axes : ndarray, shape (L, 2, 3, N)
        radii : ndarray, shape (L, 2)
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional

        Returns
        -------
        ndarray, shape (N,), float64
        """
        m = self._masks[t]
        if m is None:
            return np.zeros(axes.shape[-1])
        samples, outline_px, fg_area = m.samples, m.outline_px, m.area
        cap = np.float32(3.0 * self.sigma_px)
        s2 = np.float32(2.0 * self.sigma_px**2)
        patch = np.float32(self.sigma_px**2)
        au, av, az = project(self.K, axes) if projected_axes is None else projected_axes   # (L, 2, N)
        uncovered = outline_distances(samples, au, av, az, np.asarray(radii, np.float32), np.float32(self.K[0, 0]), cap)
        body_side = body_sum * (fg_area / patch / body_count)
        fg_side = uncovered * (outline_px / self.sigma_px)
        return -(body_side + fg_side) / s2


def _on_edge(row, edge, sigma):
    """N(0, ``sigma``) log-density of image rows ``row`` (N,) about the foreground edge ``edge`` (0 without one)."""
    return 0.0 if edge is None else -0.5 * ((row - edge) / sigma) ** 2
